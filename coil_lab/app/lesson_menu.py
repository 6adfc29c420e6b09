"""The lesson menu (F3, or the sidebar's Lessons button; ``python main.py lesson N`` opens it on lesson N).

Pick a lesson and see its goals and steps, from its README
(:func:`coil_lab.lessons.readme.lesson_text`); run a step's command with
Return: an app command (``lesson N``, ``watch``, ``drive``, ``compare``)
sets the app up in place, any other (``lesson N --headless``, ``eval``,
``train``) runs beside the app with its output in the panel; C runs the
exercise's check (``lesson check N``) the same way. Up / Down choose,
Esc goes back (the lesson, then the list, then closed). While the menu is
open the simulation waits; a command it started runs on.
"""

from __future__ import annotations

import re
import subprocess
import sys
import threading
from pathlib import Path

import pygame

from coil_lab.lessons import LESSONS, get_lesson
from coil_lab.lessons.readme import lesson_text
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

APP_COMMANDS = ("watch", "drive", "compare")
MAIN = str(Path(__file__).resolve().parents[2] / "main.py")


def plain_markdown(message: str) -> str:
    """A README's sentence as the panel shows it: **bold**, *emphasis* and `code` marks taken off, [links](…)
    as their words ("*drive*" showed with its asterisks: issue 28)."""
    message = re.sub(r"\[([^\]]+)\]\([^)]*\)", r"\1", message)
    message = re.sub(r"(\*\*|__)(?=\S)(.+?)(?<=\S)\1", r"\2", message)
    message = re.sub(r"(?<![\w*])\*(?=\S)([^*]+?)(?<=\S)\*(?![\w*])", r"\1", message)
    return message.replace("`", "").replace("→", "->")  # the bundled Noto Sans has no arrow: it drew a box


def mono_font(size: float) -> pygame.font.Font:
    """A fixed-width font at logical ``size`` (pygame_gui's Fira Code), so a command's tables keep their columns."""
    key = (size, text.px(size))
    if key not in _MONO:
        path = None
        try:
            import pygame_gui  # noqa: PLC0415 - optional: may be missing

            candidate = Path(pygame_gui.__file__).parent / "data" / "FiraCode-Regular.ttf"
            path = str(candidate) if candidate.exists() else None
        except ImportError:
            pass
        _MONO[key] = pygame.font.Font(path, text.px(size))
    return _MONO[key]


_MONO: dict = {}


def tail_with_heading(lines: list[str], room: int) -> list[str]:
    """The last ``room`` lines of a command's output; when they begin inside a table (a block of indented
    rows), the table's heading (the line above the block) is kept as the first line, so the rows shown keep
    their column names (lesson output run from the menu lost them: issue 28)."""
    if room <= 0:
        return []
    if len(lines) <= room:
        return list(lines)
    start = len(lines) - room
    if room < 3 or not lines[start].startswith(" ") or not lines[start].strip():
        return lines[start:]
    head = start
    while head > 0 and lines[head - 1].startswith(" ") and lines[head - 1].strip():
        head -= 1
    head -= 1
    if head < 0 or not lines[head].strip():
        return lines[start:]
    return [lines[head], *lines[start + 1:]]


class Job:
    """A command running beside the app; its output lines are collected as they come."""

    def __init__(self, argv: list[str], cmd: list[str]) -> None:
        self.argv = argv
        self.lines: list[str] = []
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     errors="backslashreplace", bufsize=1)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
        self.proc.stdout.close()

    @property
    def code(self) -> int | None:
        return self.proc.poll()

    def wait(self, timeout: float | None = None) -> int:
        code = self.proc.wait(timeout)
        self._reader.join(timeout)
        return code

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()


class LessonMenu:
    def __init__(self) -> None:
        self.visible = False
        self.lesson: int | None = None  # the lesson shown (None: the list)
        self.choice = 0  # the highlighted lesson (list) or command (a lesson)
        self.current: int | None = None  # the lesson the app was last set up for (its badge)
        self.job: Job | None = None
        self._text = {}

    # ------------------------------------------------------------------ what it shows
    @staticmethod
    def lessons():
        return LESSONS

    def text_of(self, n: int):
        if n not in self._text:
            self._text[n] = lesson_text(get_lesson(n))
        return self._text[n]

    def commands(self) -> list[tuple[int, list[str]]]:
        """(step number, argv) of every command of the lesson shown, in order."""
        if self.lesson is None:
            return []
        return [(i + 1, argv) for i, step in enumerate(self.text_of(self.lesson).steps) for argv in step.commands]

    # ------------------------------------------------------------------ opening and keys
    def open(self, lesson: int | None = None) -> None:
        self.visible, self.lesson, self.choice = True, lesson, 0 if lesson is None else 0
        if lesson is None and self.current is not None:
            self.choice = self.current - 1

    def back(self) -> None:
        """Esc: from a lesson to the list, from the list closed."""
        if self.lesson is not None:
            self.choice, self.lesson = self.lesson - 1, None
        else:
            self.visible = False

    def move(self, delta: int) -> None:
        n = len(self.commands()) if self.lesson is not None else len(self.lessons())
        if n:
            self.choice = (self.choice + delta) % n

    def key(self, app, event) -> None:
        """Every key while the menu is open."""
        k = event.key
        if k in (pygame.K_ESCAPE, pygame.K_BACKSPACE):
            self.back()
        elif k in (pygame.K_F3,):
            self.visible = False
        elif k in (pygame.K_UP, pygame.K_w):
            self.move(-1)
        elif k in (pygame.K_DOWN, pygame.K_s, pygame.K_TAB):
            self.move(1)
        elif pygame.K_1 <= k <= pygame.K_8 and self.lesson is None:
            self.lesson, self.choice = k - pygame.K_0, 0
        elif k == pygame.K_c and self.lesson is not None:
            self.run(app, ["lesson", "check", str(self.lesson)])
        elif k in (pygame.K_RETURN, pygame.K_KP_ENTER):
            if self.lesson is None:
                self.lesson, self.choice = self.choice + 1, 0
            elif self.commands():
                self.run(app, self.commands()[self.choice][1])

    # ------------------------------------------------------------------ running a step
    def command_for(self, argv: list[str]) -> list[str]:
        """The process a command of a lesson runs as (tests replace this)."""
        return [sys.executable, MAIN, *argv]

    def run(self, app, argv: list[str]) -> None:
        """Run a step's command: in the app when it is an app command, else beside it."""
        if argv[:1] == ["lesson"] and len(argv) == 2 and argv[1].isdigit():
            lesson = get_lesson(int(argv[1]))
            if lesson.app:
                self._in_app(app, lesson.app_command(), int(argv[1]))
                return
        if argv[:1] and argv[0] in APP_COMMANDS and "--record" not in argv:
            self._in_app(app, argv, self.lesson)
            return
        if self.job is not None and self.job.code is None:
            app.toast(f"`python main.py {' '.join(self.job.argv)}` is still running: wait for it", COLOURS["warn"])
            return
        try:
            self.job = Job(argv, self.command_for(argv))
        except OSError as exc:
            app.toast(f"could not run python main.py {' '.join(argv)}: {exc}", COLOURS["bad"], 6.0)

    def _in_app(self, app, argv, lesson) -> None:
        if app.ask_first(f"Open lesson {lesson}'s step?", lambda: self._in_app(app, argv, lesson)):
            self.visible = False  # the question, and your drive behind it
            return
        if app.apply_command(argv):
            self.current = lesson
            self.visible = False
            app.toast(f"lesson {lesson}: python main.py {' '.join(argv)} (F3: the lesson's steps)", COLOURS["good"])

    def close(self) -> None:
        if self.job is not None:
            self.job.stop()

    # ------------------------------------------------------------------ drawing
    def draw(self, surf: pygame.Surface, area: pygame.Rect) -> pygame.Rect:
        shade = pygame.Surface(area.size, pygame.SRCALPHA)
        shade.fill((0, 0, 0, 160))
        surf.blit(shade, area.topleft)
        card = area.inflate(-2 * text.px(16), -2 * text.px(16))
        draw.panel(surf, card, alpha=245)
        pad = text.px(18)
        x, y, width = card.left + pad, card.top + pad, card.width - 2 * pad
        lines = self._lines(width)
        job_h = self._job_height(card)
        bottom = card.bottom - pad - job_h
        for size, colour, bold, line in lines:
            h = text.line_height(size, bold) + text.px(2)
            if y + h > bottom:
                text.blit(surf, "…", (x, y), 12, COLOURS["muted"])
                break
            text.blit(surf, line, (x, y), size, colour, bold=bold)
            y += h
        if job_h:
            self._draw_job(surf, pygame.Rect(x, card.bottom - pad - job_h, width, job_h))
        return card

    def _lines(self, width: int) -> list[tuple]:
        muted, body, title = COLOURS["muted"], (215, 218, 226), COLOURS["title"]
        out = []

        def para(message, size=13, colour=body, bold=False, indent=""):
            message = plain_markdown(message)
            for i, part in enumerate(text.wrap(message, width - text.px(24), size, bold)):
                out.append((size, colour, bold, (indent if i == 0 else " " * len(indent)) + part))

        if self.lesson is None:
            out.append((18, title, True, "Lessons"))
            para("Up / Down or 1-8 choose, Return opens, Esc closes. Each lesson's README is in lessons/.", 12, muted)
            out.append((8, muted, False, ""))
            for i, lesson in enumerate(self.lessons()):
                on = i == self.choice
                mark = "> " if on else "   "
                out.append((14, COLOURS["agent"] if on else title, True,
                            f"{mark}{lesson.number}. {lesson.title}  ({lesson.minutes})"))
                para(lesson.summary, 12, body if on else muted, indent="      ")
            return out

        lesson, words = get_lesson(self.lesson), self.text_of(self.lesson)
        out.append((18, title, True, f"Lesson {lesson.number}: {lesson.title}"))
        para("Up / Down choose a command, Return runs it (app commands set the app up), C checks your exercise "
             f"({lesson.folder.name}/{lesson.exercise}), Esc: the list.", 12, muted)
        out.append((8, muted, False, ""))
        for goal in words.goals:
            para(goal, 13, body, indent="• ")
        out.append((8, muted, False, ""))
        k = 0
        for i, step in enumerate(words.steps):
            para(step.text, 13, body, indent=f"{i + 1}. ")
            for argv in step.commands:
                on = k == self.choice
                where = "in the app" if self._is_app(argv) else "beside the app"
                out.append((12, COLOURS["agent"] if on else COLOURS["good"], on,
                            f"{'> ' if on else '   '}   $ python main.py {' '.join(argv)}   ({where})"))
                k += 1
        return out

    @staticmethod
    def _is_app(argv) -> bool:
        return (argv[:1] == ["lesson"] and len(argv) == 2) or (argv[:1] and argv[0] in APP_COMMANDS
                                                               and "--record" not in argv)

    def _job_height(self, card) -> int:
        return 0 if self.job is None else min(card.height // 3, 9 * text.line_height(11) + text.px(16))

    def _draw_job(self, surf, box: pygame.Rect) -> None:
        job = self.job
        draw.panel(surf, box, colour=(8, 9, 12), alpha=250)
        code = job.code
        state = "running …" if code is None else ("done" if code == 0 else f"exit code {code}")
        colour = COLOURS["muted"] if code is None else (COLOURS["good"] if code == 0 else COLOURS["bad"])
        text.blit(surf, f"$ python main.py {' '.join(job.argv)}   {state}", (box.left + text.px(8),
                  box.top + text.px(4)), 11, colour, bold=True)
        font = mono_font(11)
        line_h = font.get_linesize()
        room = (box.height - text.px(12)) // line_h - 1
        y = box.top + text.px(6) + text.line_height(11)
        for line in tail_with_heading(job.lines, room):
            while font.size(line)[0] > box.width - text.px(16) and len(line) > 8:
                line = line[:-8] + "…"
            surf.blit(font.render(line, True, (200, 204, 214)), (box.left + text.px(8), y))
            y += line_h

    def draw_badge(self, surf: pygame.Surface, free: pygame.Rect) -> None:
        """"Lesson N: title (F3)" at the top of the free area while the app is set up for a lesson."""
        if self.current is None or self.visible:
            return

        label = f"Lesson {self.current}: {get_lesson(self.current).title}  (F3: its steps)"
        s = text.render(label, 12, COLOURS["title"], True)
        box = s.get_rect(midtop=(free.centerx, free.top + text.px(6))).inflate(text.px(14), text.px(6))
        draw.panel(surf, box, alpha=200, border=COLOURS["good"])
        surf.blit(s, s.get_rect(center=box.center))
