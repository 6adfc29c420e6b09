"""What a user reads from the CLI, frozen, so a reorganisation of the code can show it changed nothing (issue 30).

It collects, in one text file:

* every help text: ``python main.py -h`` and every subcommand's and sub-subcommand's ``-h``, at 100 columns;
* every message of the fuzz tables' command lines (``benchmarks/fuzz_inputs.py``: ``cli_cases`` and
  ``third_pass_cases``): the exit code, stdout and stderr of each, run in a forked worker, with the temporary
  folder's path written as ``<TMP>``.

The committed reports are checked by the tests that rebuild them from their runs (``tests/test_studies.py``,
``tests/test_experiments_report.py``), so they are not repeated here.

    python benchmarks/house_snapshot.py --write before.txt     # on the code before the change
    python benchmarks/house_snapshot.py --check before.txt     # after it: prints the differences, exit 1 if any
"""

from __future__ import annotations

import argparse
import difflib
import importlib.util
import os
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["COLUMNS"] = "100"
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def _fuzz():
    spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "benchmarks" / "fuzz_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def help_texts() -> list[str]:
    """Every parser's help, depth first: the top level, each subcommand, each sub-subcommand."""
    from coil_lab.cli.entry import build_parser

    out = []

    def walk(parser: argparse.ArgumentParser) -> None:
        out.append(f"=== help: {parser.prog}\n{parser.format_help()}")
        for action in parser._actions:  # noqa: SLF001 - argparse keeps its subparsers here
            if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
                for name in sorted(action.choices):
                    walk(action.choices[name])

    walk(build_parser())
    return out


def _normalise(text: str, tmp: str) -> str:
    text = text.replace(os.path.realpath(tmp), "<TMP>").replace(tmp, "<TMP>")
    text = re.sub(r"pid \d+", "pid N", text)
    return re.sub(r"\d+(\.\d+)? ?(s|ms)\b", "T s", text)  # a duration printed in a message is not its text


def messages() -> list[str]:
    fuzz = _fuzz()
    import coil_lab.cli  # noqa: F401 - imported before the forks, as tests/test_fuzz_table.py does

    runner = fuzz.Runner(timeout=120.0)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        cases = [(name, argv, {}, None) for name, argv, _ in fuzz.cli_cases(base / "cli")]
        cases += [(c["name"], c["argv"], c.get("env") or {}, c.get("cwd")) for c in fuzz.third_pass_cases(base / "third")]
        for name, argv, env, cwd in cases:
            result = runner.run(argv, env=env, cwd=cwd)
            body = result.get("exc") or f"rc {result['rc']}\n--- stdout\n{result['out']}--- stderr\n{result['err']}"
            out.append(_normalise(f"=== case: {name}: {' '.join(map(str, argv))}\n{body}", tmp))
    return out


def snapshot() -> str:
    return "\n".join(help_texts() + messages())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--write", metavar="FILE", help="write the snapshot to FILE")
    what.add_argument("--check", metavar="FILE", help="compare with FILE; print the differences; exit 1 if any")
    args = parser.parse_args(argv)
    now = snapshot()
    if args.write:
        Path(args.write).write_text(now, encoding="utf-8")
        print(f"{args.write}: {now.count('=== help:')} help texts, {now.count('=== case:')} cases")
        return 0
    before = Path(args.check).read_text(encoding="utf-8")
    diff = list(difflib.unified_diff(before.splitlines(), now.splitlines(), "before", "now", lineterm=""))
    print("\n".join(diff) if diff else f"identical: {now.count('=== help:')} help texts, "
                                       f"{now.count('=== case:')} cases")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
