"""A scripted first-time driver for the app's tests and benchmarks: it looks at the screen at a human rate and
presses and lets go of the arrow keys, as pygame events posted to the real window (issue 28).

Every ``1 / decisions_per_s`` wall seconds (5 a second by default) it reads what a student sees drawn: the
dial's G (the centre guide's suggestion) and A (the wheel now). It then holds Left when G is more than ``band``
degrees left of A, Right when it is more than ``band`` right, and lets go otherwise. Between two decisions the
key it chose stays down (or up): it never sets the steering itself. Its reaction is the decision interval
itself, plus ``delay_s``: it acts on what it saw one look ago.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pygame

from tests.helpers.app_window import DT, key


@dataclass
class ScriptedHuman:
    decisions_per_s: float = 5.0
    band: float = 3.0  # degrees of G - A it lets pass without a key
    delay_s: float = 0.0  # a look's information is used this much later (0: at once)
    held: int | None = None  # the key held now
    presses: int = 0
    _seen: list = field(default_factory=list)

    def look(self, app) -> float:
        run = app.run
        g = run.current_suggestions[0][1] if run.current_suggestions else 0.0
        return float(g) - float(run.world.steering_deg)

    def decide(self, error: float) -> int | None:
        if error > self.band:
            return pygame.K_LEFT
        if error < -self.band:
            return pygame.K_RIGHT
        return None

    def press(self, want: int | None) -> None:
        if want == self.held:
            return
        if self.held is not None:
            key(self.held, down=False)
        if want is not None:
            key(want)
            self.presses += 1
        self.held = want

    def drive(self, app, seconds: float, until=None, dt: float = DT) -> int:
        """Drive for ``seconds`` of wall time (frames of ``dt``: the app's fixed frame), or until ``until()``;
        returns the frames run."""
        every = max(1, round(1.0 / (self.decisions_per_s * dt)))
        lag = max(0, round(self.delay_s / (every * dt)))
        n = int(seconds / dt)
        if app.run.waiting:  # Drive mode waits for the first key: Up starts, as the HUD says
            key(pygame.K_UP)
            key(pygame.K_UP, down=False)
        for i in range(n):
            if i % every == 0:
                self._seen.append(self.look(app))
                if len(self._seen) > lag:
                    self.press(self.decide(self._seen.pop(0)))
            app.frame(dt)
            if until is not None and until():
                self.press(None)
                app.frame(dt)
                return i + 1
        self.press(None)
        return n
