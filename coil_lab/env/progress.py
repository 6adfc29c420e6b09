"""Progress along the centre line and lap counting.

Progress is the car's position projected onto the track's centre line,
accumulated as a signed distance since the start: driving backwards takes it
down again, so a lap only counts once the car has really gone round the whole
loop — never by crossing the start line back and forth.
"""

from __future__ import annotations

import numpy as np

from coil_lab.tracks.geometry import project_onto_polyline


class Progress:
    """Tracks distance driven along a closed centre line (metres, signed)."""

    def __init__(self, centre_line: np.ndarray) -> None:
        self.points = np.asarray(centre_line, dtype=float)
        nxt = np.roll(self.points, -1, axis=0)
        self.seg = nxt - self.points
        self.seg_len2 = np.maximum((self.seg ** 2).sum(axis=1), 1e-12)
        seg_len = np.sqrt(self.seg_len2)
        self.cum = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
        self.length = float(seg_len.sum())
        self.seg_len = seg_len
        self._n = len(self.points)
        self._lists = (self.points[:, 0].tolist(), self.points[:, 1].tolist(), self.seg[:, 0].tolist(),
                       self.seg[:, 1].tolist(), self.seg_len2.tolist())
        self._cum = self.cum.tolist()
        self._len = seg_len.tolist()
        self._resets: dict = {}
        self.index = 0
        self.along = 0.0  # position along the loop, [0, length)
        self.total = 0.0  # signed distance driven since reset
        self.lateral2 = 0.0  # squared distance from the centre line

    def reset(self, position, remember: bool = True) -> None:
        """Start counting from ``position`` (a global search over the whole centre line, memoised if ``remember``)."""
        key = (float(position[0]), float(position[1]))
        found = self._resets.get(key)
        if found is None:
            idx = np.arange(self._n)
            index, t, lateral2 = project_onto_polyline(np.asarray(key), self.points, self.seg, self.seg_len2, idx)
            along = self.cum[index] + t * self.seg_len[index]
            total = along - self.length if along > self.length / 2 else along  # just behind the start line
            found = (index, lateral2, along % self.length, total)
            if remember:
                self._resets[key] = found
        self.index, self.lateral2, self.along, self.total = found

    def update(self, position) -> float:
        """Project ``position`` (near the last one) and return the total distance driven.

        A local walk along the polyline from the last segment: forward while the
        projection falls past a segment's end, backward while it falls before its start.
        """
        px, py = float(position[0]), float(position[1])
        xs, ys, dxs, dys, l2s = self._lists
        n = self._n
        i = self.index
        for _ in range(n):
            t = ((px - xs[i]) * dxs[i] + (py - ys[i]) * dys[i]) / l2s[i]
            if t > 1.0:
                i = i + 1 if i + 1 < n else 0
            elif t < 0.0:
                j = i - 1 if i > 0 else n - 1
                tj = ((px - xs[j]) * dxs[j] + (py - ys[j]) * dys[j]) / l2s[j]
                if tj <= 1.0:
                    i = j
                else:  # in the wedge outside a corner: this vertex is the nearest point
                    t = 0.0
                    break
            else:
                break
        t = min(max(t, 0.0), 1.0)
        ex = px - xs[i] - t * dxs[i]
        ey = py - ys[i] - t * dys[i]
        self.lateral2 = ex * ex + ey * ey
        self.index = i
        along = self._cum[i] + t * self._len[i]
        delta = along - self.along
        half = self.length / 2
        if delta > half:
            delta -= self.length
        elif delta < -half:
            delta += self.length
        self.along = along
        self.total += delta
        return self.total
