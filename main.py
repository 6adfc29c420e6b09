"""COIL Lab entry point: ``python main.py`` opens the desktop demo; ``python main.py --help`` lists subcommands."""

import sys

from coil_lab.cli import main

if __name__ == "__main__":
    sys.exit(main())
