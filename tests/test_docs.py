"""The manual's files hang together: every page in mkdocs.yml's nav exists, and every relative link in the
README (which GitHub and PyPI show outside the site) reaches a file. Plain text checks, no mkdocs needed;
``mkdocs build --strict`` (in .ci/run) checks the links inside the site."""

import contextlib
import io
import re
import shlex
from pathlib import Path
from urllib.parse import unquote

import pytest

from coil_lab.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# [text](target) and ![alt](target); a target ends at whitespace (a title may follow) or the closing bracket
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)


def nav_pages(text: str) -> list[str]:
    """The .md files named in mkdocs.yml's nav, in order (the nav is a YAML list of `Title: page.md` or `- page.md`)."""
    nav = text.split("\nnav:", 1)
    assert len(nav) == 2, "mkdocs.yml has no nav"
    body = re.split(r"\n(?=\S)", nav[1], maxsplit=1)[0]  # up to the next top-level key
    return re.findall(r"^\s*-\s+(?:[^\n]*?:\s+)?\"?([^\s\"]+\.md)\"?\s*$", body, re.M)


def relative_links(markdown: str) -> list[str]:
    """Link targets that point into the repository (no scheme, no bare #anchor), outside code blocks and spans."""
    text = FENCE.sub("", markdown)
    text = re.sub(r"`[^`\n]*`", "", text)
    out = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue
        out.append(target)
    return out


def test_nav_parser_reads_titles_and_bare_pages():
    text = "site_name: x\nnav:\n  - Home: index.md\n  - Part:\n      - part.md\n      - \"A: b\": sub/b.md\nplugins: []\n"
    assert nav_pages(text) == ["index.md", "part.md", "sub/b.md"]


def test_link_finder_skips_urls_anchors_and_code():
    md = "[a](docs/a.md#x) ![p](pic.png \"t\") [u](https://x.org) [h](#here) `[c](no.md)`\n```\n[d](no2.md)\n```\n"
    assert relative_links(md) == ["docs/a.md#x", "pic.png"]


def test_every_nav_page_exists():
    pages = nav_pages((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    assert "index.md" in pages and len(pages) >= 15, pages
    missing = [p for p in pages if not (DOCS / p).is_file()]
    assert not missing, f"mkdocs.yml's nav names pages that docs/ does not have: {missing}"
    assert len(set(pages)) == len(pages), "a page is in the nav twice"


def test_every_manual_page_is_in_the_nav():
    pages = set(nav_pages((ROOT / "mkdocs.yml").read_text(encoding="utf-8")))
    loose = sorted(p.name for p in DOCS.glob("*.md") if p.name not in pages)
    assert not loose, f"docs/ pages missing from mkdocs.yml's nav: {loose}"
    # a committed report (docs/results/**/report.md) is a page too: the strict build refuses one left out
    reports = sorted(p.relative_to(DOCS).as_posix() for p in (DOCS / "results").rglob("report.md"))
    assert reports, "no committed reports under docs/results"
    loose = [r for r in reports if r not in pages]
    assert not loose, f"reports missing from mkdocs.yml's nav: {loose}"


@pytest.mark.parametrize("name", ["README.md"])
def test_readme_links_resolve(name):
    path = ROOT / name
    links = relative_links(path.read_text(encoding="utf-8"))
    assert links, f"{name} links to no page"
    broken = [t for t in links if not (path.parent / unquote(t.split("#", 1)[0])).is_file()]
    assert not broken, f"{name} links to files that do not exist: {broken}"


def manual_commands() -> list[tuple[str, str, bool]]:
    """(file, command, whole) for every `python main.py ...` in README.md and docs/*.md: each line of a sh block
    (whole: it must parse as given) and each inline code span (a mention: its command and options must exist)."""
    found = []
    for path in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        text, name = path.read_text(encoding="utf-8"), str(path.relative_to(ROOT))
        for block in re.findall(r"```(?:sh|bash)\n(.*?)```", text, re.S):
            for line in block.splitlines():
                line = line.split("  #")[0].strip()
                if line.startswith("python main.py"):
                    found.append((name, line, True))
        prose = re.sub(r"```.*?```", "", text, flags=re.S).replace("\n", " ")
        found += [(name, span.strip(), False) for span in re.findall(r"`(python main\.py[^`]*)`", prose)]
    return found


COMMANDS = manual_commands()
PARSER = build_parser()  # built once, at collection: its first build imports every subcommand (seconds)


def test_the_manual_has_commands():
    assert len(COMMANDS) >= 50 and any(f == "README.md" for f, _, _ in COMMANDS)


@pytest.mark.parametrize("file,command,whole", COMMANDS, ids=[f"{f}:{c[15:55]}" for f, c, _ in COMMANDS])
def test_every_command_in_the_manual_exists(file, command, whole):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            PARSER.parse_args(shlex.split(command)[2:])
            return
        except SystemExit as exc:
            if not exc.code:
                return  # --help
    message = err.getvalue().strip().splitlines()[-1]
    if not whole and "arguments are required" in message:
        return  # a mention in the text (`python main.py report`) leaves out what a real call needs
    pytest.fail(f"{file}: `{command}`: {message}")


def test_readme_stays_short_and_keeps_the_test_command():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) < 200, "the README is the short summary; the reference goes in docs/"
    after = text.split("<!-- test-command -->", 1)
    assert len(after) == 2 and after[1].lstrip().startswith("```sh\n"), ".ci/run reads the block after the marker"


def test_sphinx_roles_become_markdown_code_in_the_api_reference():
    pytest.importorskip("griffe", reason="the manual's tools (requirements-docs.txt)")
    import importlib.util

    spec = importlib.util.spec_from_file_location("griffe_roles", DOCS / "griffe_roles.py")
    roles = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(roles)
    text = "See :func:`~coil_lab.agents.evaluate.evaluate`, :class:`Track <coil_lab.tracks.Track>`, :mod:`coil_lab.env`."
    assert roles.ROLE.sub(roles.plain, text) == "See `evaluate`, `Track`, `coil_lab.env`."
    assert roles.ROLE.sub(roles.plain, "`:serialized:` values") == "`:serialized:` values"
