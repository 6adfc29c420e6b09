"""COIL Lab entry point: ``python main.py`` opens the desktop demo; ``python main.py --help`` lists subcommands."""

import sys

if __name__ == "__main__":
    try:  # the window and its loading card first, before the rest loads (coil_lab.app.loading)
        from coil_lab.app.loading import open_early
    except ImportError:  # a build without the desktop app: the CLI says so
        open_early = None
    if open_early is not None:
        open_early(sys.argv[1:])
    from coil_lab.cli import main

    sys.exit(main())
