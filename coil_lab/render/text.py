"""Text helpers for drawing on pygame surfaces (fonts only; no display needed)."""

from __future__ import annotations


def wrap_text(text: str, font, width: int) -> list[str]:
    """Split ``text`` into lines no wider than ``width`` pixels in ``font`` (a word longer than that gets a line)."""
    lines, line = [], ""
    for word in text.split():
        trial = f"{line} {word}".strip()
        if font.size(trial)[0] <= width or not line:
            line = trial
        else:
            lines.append(line)
            line = word
    if line:
        lines.append(line)
    return lines
