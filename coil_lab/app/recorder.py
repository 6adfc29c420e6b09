"""Screenshots (PNG) and recordings (GIF with Pillow, MP4 with imageio-ffmpeg), overlays included.

A GIF keeps its frames in memory until it is written, so each frame is stored
zlib-compressed (the dark picture compresses about tenfold) and the recording
stops itself after ``max_seconds``. An MP4 streams to ffmpeg as it goes.
Files are written atomically: to a temporary name, then renamed.
"""

from __future__ import annotations

import os
import threading
import time
import zlib
from pathlib import Path

import pygame


def timestamped(folder: str | os.PathLike, suffix: str) -> Path:
    Path(folder).mkdir(parents=True, exist_ok=True)
    return Path(folder) / f"coil-lab-{time.strftime('%Y%m%d-%H%M%S')}{suffix}"


def save_png(surface: pygame.Surface, path: str | os.PathLike) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part.png")
    pygame.image.save(surface, str(tmp))
    os.replace(tmp, path)
    return path


def mp4_available() -> bool:
    try:
        import imageio_ffmpeg  # noqa: F401  (only whether it is there)
    except ImportError:
        return False
    return True


class Recorder:
    """Records frames of a surface to ``path`` (``.gif`` or ``.mp4``) at ``fps`` frames per second."""

    def __init__(self, path: str | os.PathLike, fps: float = 20.0, max_width: int = 960,
                 max_seconds: float = 60.0) -> None:
        self.path = Path(path)
        self.kind = self.path.suffix.lower().lstrip(".")
        if self.kind not in ("gif", "mp4"):
            raise ValueError(f"{self.path}: can record .gif or .mp4, not {self.path.suffix or 'no extension'}")
        if self.kind == "mp4" and not mp4_available():
            raise ValueError(f"{self.path}: MP4 needs the imageio-ffmpeg package (pip install -r requirements.txt); "
                             "record a .gif instead")
        self.fps = float(fps)
        self.max_width = max_width
        self.max_frames = int(max_seconds * fps) if max_seconds else None
        self.frames = 0
        self._gif: list[bytes] = []
        self._size = None
        self._writer = None
        self._since = 0.0
        self.done = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(self.path.name + ".part" + self.path.suffix)

    @property
    def full(self) -> bool:
        return self.max_frames is not None and self.frames >= self.max_frames

    def due(self, dt: float) -> bool:
        """Real-time recording: whether a frame is due after ``dt`` more seconds of wall time."""
        self._since += dt
        if self._since + 1e-9 >= 1.0 / self.fps:
            self._since = max(0.0, self._since - 1.0 / self.fps)
            return True
        return False

    def add(self, surface: pygame.Surface) -> None:
        if self.done or self.full:
            return
        w, h = surface.get_size()
        if self._size is None:
            scale = min(1.0, self.max_width / w)
            sw, sh = int(w * scale), int(h * scale)
            if self.kind == "mp4":
                sw, sh = sw - sw % 2, sh - sh % 2
            self._size = (sw, sh)
        if (w, h) != self._size:
            surface = pygame.transform.smoothscale(surface, self._size)
        raw = pygame.image.tobytes(surface, "RGB")
        if self.kind == "gif":
            self._gif.append(zlib.compress(raw, 1))
        else:
            if self._writer is None:
                import imageio.v2 as iio

                self._writer = iio.get_writer(str(self._tmp), format="FFMPEG", fps=self.fps, codec="libx264",
                                              quality=7, macro_block_size=2, pixelformat="yuv420p")
            import numpy as np

            self._writer.append_data(np.frombuffer(raw, np.uint8).reshape(self._size[1], self._size[0], 3))
        self.frames += 1

    def close(self, background: bool = False, done=None) -> threading.Thread | None:
        """Write the file (GIF: in a thread when ``background``); ``done(path, frames)`` is called after."""
        if self.done:
            return None
        self.done = True

        def finish():
            if self.kind == "gif":
                self._write_gif()
            elif self._writer is not None:
                self._writer.close()
                os.replace(self._tmp, self.path)
            if done is not None:
                done(self.path, self.frames)

        if background and self.kind == "gif":
            thread = threading.Thread(target=finish, name="coil-lab-gif", daemon=True)
            thread.start()
            return thread
        finish()
        return None

    def _write_gif(self) -> None:
        from PIL import Image

        if not self._gif:
            return
        size = self._size

        def frames():
            for blob in self._gif:
                img = Image.frombytes("RGB", size, zlib.decompress(blob))
                yield img.quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)

        it = frames()
        first = next(it)
        first.save(self._tmp, format="GIF", save_all=True, append_images=it, duration=int(round(1000 / self.fps)),
                   loop=0, optimize=False, disposal=1)
        os.replace(self._tmp, self.path)
        self._gif = []
