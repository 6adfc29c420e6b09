"""One table of keyboard actions — keys, handler, help text — that drives dispatch, the help screen and the manual's key tables.

    keys = KeyMap()
    keys.add("pause", "Space", "pause / resume", app.toggle_pause, section="Simulation")
    keys.add("faster", ["+", "]"], "faster", app.faster, section="Simulation")
    keys.add("bigger", "Ctrl+=", "larger text", app.bigger, section="Window")
    keys.note("drag / wheel", "pan / zoom", section="Camera")   # help only (mouse)
    ...
    keys.dispatch(event)          # a KEYDOWN -> its action's handler; True when one ran
    keys.run("pause")             # the same action by name (a sidebar button)
    keys.sections()               # [(section, [(keys text, help), ...]), ...] for a help screen
    keys.markdown()               # the manual's key table (docs/app.md, docs/editor.md)

A key is written as pygame names it (``Space``, ``F1``, ``Left``, ``Tab``,
``Escape``, a letter or digit) or as the character it types (``+``, ``?``,
``[``), with ``Ctrl+``, ``Shift+`` or ``Alt+`` in front. A character matches the
typed character (``event.unicode``) or its key, so ``+`` works on the main
keyboard and the keypad. A plain key ignores Shift unless an action binds the
Shift variant; it never fires with Ctrl or Alt held. ``when`` makes an action
conditional (for example only while a help page is open), so one key can do
different things in different states without an if/elif chain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pygame

_MODS = {"ctrl": pygame.KMOD_CTRL, "shift": pygame.KMOD_SHIFT, "alt": pygame.KMOD_ALT}
_KEYPAD = {"+": pygame.K_KP_PLUS, "-": pygame.K_KP_MINUS, "=": pygame.K_KP_EQUALS, "*": pygame.K_KP_MULTIPLY,
           "/": pygame.K_KP_DIVIDE, ".": pygame.K_KP_PERIOD}
_DISPLAY = {"left": "Left", "right": "Right", "up": "Up", "down": "Down", "escape": "Esc", "return": "Enter",
            "-": "−", "space": "Space", "tab": "Tab", "backspace": "Backspace", "delete": "Delete"}


@dataclass(frozen=True)
class Key:
    """One key combination: a key code and/or a typed character, and the modifiers it needs."""

    code: int | None
    char: str | None
    mods: frozenset
    spec: str

    def matches(self, event, shift_bound: bool) -> bool:
        held = {name for name, bit in _MODS.items() if event.mod & bit}
        wanted = set(self.mods)
        if "shift" not in wanted and not shift_bound:
            held.discard("shift")
        if self.char is not None and "shift" not in wanted:
            held.discard("shift")  # '+', '?' are typed with Shift on many keyboards
        if held != wanted:
            return False
        if self.char is not None and getattr(event, "unicode", "") == self.char:
            return True
        if self.code is not None and event.key == self.code:
            return True
        return self.char is not None and event.key == _KEYPAD.get(self.char, -1)

    @property
    def label(self) -> str:
        mods = [m.capitalize() for m in ("ctrl", "alt", "shift") if m in self.mods]
        base = "+" if self.spec.endswith("+") else self.spec.split("+")[-1]
        base = _DISPLAY.get(base.lower(), base.upper() if len(base) == 1 else base)
        return "+".join(mods + [base])


def parse_key(spec: str) -> Key:
    """``"Ctrl+Shift+S"`` -> a :class:`Key`; raises ``ValueError`` for a name pygame does not know."""
    if spec == "+" or spec.endswith("++"):
        parts = [p for p in spec[:-1].split("+") if p] + ["+"]
    else:
        parts = spec.split("+")
    *mods, base = parts
    mods = frozenset(m.lower() for m in mods)
    unknown = mods - set(_MODS)
    if unknown:
        raise ValueError(f"key {spec!r}: unknown modifier {sorted(unknown)[0]!r}")
    char = base if len(base) == 1 and not base.isalnum() else None
    code = key_code(base)
    if code is None and char is None:
        raise ValueError(f"key {spec!r}: pygame knows no key {base!r}")
    return Key(code, char, mods, spec)


_SYMBOLS = {"=": "EQUALS", "-": "MINUS", "+": "PLUS", "[": "LEFTBRACKET", "]": "RIGHTBRACKET", "?": "QUESTION",
            "/": "SLASH", ",": "COMMA", ".": "PERIOD", ";": "SEMICOLON", "'": "QUOTE", "`": "BACKQUOTE",
            "\\": "BACKSLASH", "*": "ASTERISK"}


def key_code(name: str) -> int | None:
    """pygame's key code for a key name (``Space``, ``F1``, ``PageDown``, ``a``, ``7``, ``=``), or None."""
    if len(name) == 1:
        attr = "K_" + (name.lower() if name.isalnum() else _SYMBOLS.get(name, ""))
    else:
        attr = "K_" + name.upper()
    code = getattr(pygame, attr, None)
    return code if isinstance(code, int) else None


@dataclass
class Action:
    """An action: its ``name``, ``keys``, one line of ``help``, its ``handler`` and help ``section``."""

    name: str
    keys: list = field(default_factory=list)
    help: str = ""
    handler: Callable | None = None
    section: str = "General"
    when: Callable[[], bool] | None = None
    label: str | None = None  # how the help screen writes its keys (default: from ``keys``)
    in_help: bool = True

    @property
    def key_text(self) -> str:
        if self.label is not None:
            return self.label
        return " / ".join(k.label for k in self.keys)

    def active(self) -> bool:
        return self.when is None or bool(self.when())


class KeyMap:
    """Actions in the order they were added; see the module docstring."""

    def __init__(self) -> None:
        self.actions: dict[str, Action] = {}

    def add(self, name: str, keys, help: str = "", handler: Callable | None = None, *, section: str = "General",
            when: Callable[[], bool] | None = None, label: str | None = None, in_help: bool = True) -> Action:
        """Register ``name`` with ``keys`` (a spec or a list of specs); returns the action."""
        specs = [keys] if isinstance(keys, str) else list(keys or [])
        action = Action(name, [parse_key(s) for s in specs], help, handler, section, when, label, in_help)
        if name in self.actions:
            raise ValueError(f"action {name!r} is registered twice")
        self.actions[name] = action
        return action

    def note(self, keys_text: str, help: str, section: str = "General") -> Action:
        """A help-only entry (mouse, gamepad): shown on the help screen and in the manual, never dispatched."""
        name = f"note:{section}:{keys_text}"
        action = Action(name, [], help, None, section, label=keys_text)
        self.actions[name] = action
        return action

    def bind(self, name: str, handler: Callable) -> None:
        self.actions[name].handler = handler

    def __getitem__(self, name: str) -> Action:
        return self.actions[name]

    def codes(self, name: str) -> set:
        """The key codes of an action (for keys that are held, like steering)."""
        return {k.code for k in self.actions[name].keys if k.code is not None}

    def find(self, event) -> Action | None:
        """The active action a KEYDOWN event triggers (a binding with modifiers wins over a plain one)."""
        if event.type != pygame.KEYDOWN:
            return None
        shift_bound = self._shift_bound(event)
        candidates = [(len(k.mods), a) for a in self.actions.values() if a.handler is not None
                      for k in a.keys if k.matches(event, shift_bound) and a.active()]
        if not candidates:
            return None
        return max(candidates, key=lambda c: c[0])[1]

    def _shift_bound(self, event) -> bool:
        return any("shift" in k.mods and k.code == event.key for a in self.actions.values() for k in a.keys)

    def dispatch(self, event) -> bool:
        """Run the handler of the action ``event`` triggers; True when one ran."""
        action = self.find(event)
        if action is None:
            return False
        action.handler()
        return True

    def run(self, name: str, *args):
        """Run action ``name``'s handler (a button or menu doing what a key does)."""
        return self.actions[name].handler(*args)

    def sections(self) -> list[tuple[str, list[tuple[str, str]]]]:
        """The help: [(section, [(keys, help), ...]), ...] in registration order."""
        out: dict[str, list] = {}
        for a in self.actions.values():
            if a.in_help and a.help:
                out.setdefault(a.section, []).append((a.key_text, a.help))
        return list(out.items())

    def markdown(self) -> str:
        """The key table as Markdown (the manual's)."""
        rows = ["| keys | action |", "| --- | --- |"]
        for section, items in self.sections():
            rows.append(f"| **{section}** | |")
            for keys, what in items:
                ktext = " / ".join(f"`{k.strip()}`" for k in keys.split(" / "))
                rows.append(f"| {ktext} | {what.replace('|', chr(92) + '|')} |")
        return "\n".join(rows)
