"""A griffe extension for the API reference: Sphinx roles in docstrings (:func:`x`, :class:`~a.b.C`) become
Markdown code (`x`, `C`), since mkdocstrings reads the docstrings as Markdown. Loaded by mkdocs.yml."""

import re

import griffe

ROLE = re.compile(r":(?:func|class|meth|attr|mod|data|exc|obj):`([^`]+)`")


def plain(match: re.Match) -> str:
    """`~a.b.C` -> `C`; `title <a.b.C>` -> `title`; `a.b.C` stays whole."""
    target = match.group(1).strip()
    named = re.fullmatch(r"(.+?)\s*<[^>]+>", target)
    if named:
        target = named.group(1)
    elif target.startswith("~"):
        target = target[1:].rsplit(".", 1)[-1]
    return f"`{target}`"


class SphinxRoles(griffe.Extension):
    def on_object(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(plain, obj.docstring.value)
