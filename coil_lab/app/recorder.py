"""Screenshots (PNG) and recordings (MP4 with imageio-ffmpeg, GIF with Pillow), overlays included.

MP4 is the kind to send (:func:`default_kind`: MP4 wherever imageio-ffmpeg's wheel, which ships ffmpeg,
is installed): it streams to ffmpeg as it goes, about 0.12 MB a second of the app's view at 1280×720. A GIF keeps its
frames in memory until it is written, so each frame is stored zlib-compressed (the dark picture
compresses about tenfold) and the recording stops itself after ``max_seconds``. When it is written the
GIF is made to fit ``max_bytes`` (default under 10 MB: a lap of the app): one palette for the whole
recording, each frame stored as what changed since the last one (unchanged pixels transparent, cropped
to the changed box), and, if that is still too big, every second or third frame dropped (never below 6.5
frames a second) and then the picture scaled down (never below 480 pixels wide), as a sample of frames
encoded each way predicts. Progress goes to the terminal (stderr) while frames are taken and while the
file is written. Files are written atomically: to a temporary name, then renamed.
"""

from __future__ import annotations

import io
import os
import sys
import threading
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pygame

GIF_MAX_BYTES = 9_500_000  # a recording's GIF stays under 10 MB (a lap of the app at its default size)
GIF_MIN_FPS = 6.5  # frames are dropped to fit, down to this rate (every third frame of 20 a second)
GIF_COLOURS = 96  # one palette for the whole recording: the app's dark views need few (fewer compress better)
GIF_MIN_WIDTH = 480  # then the picture is scaled down, down to this width
TRANSPARENT = 255  # the palette index of "unchanged since the last frame"
MP4_QUALITY = 5  # imageio's 0-10 (x264's CRF 25): the app's flat colours and text stay sharp, a lap about 5 MB
PROGRESS_EVERY_S = 5.0  # a line of progress per this many seconds of recorded video


def default_kind() -> str:
    """The recording kind to offer first: ``"mp4"`` where imageio-ffmpeg (and so ffmpeg) is installed, else ``"gif"``."""
    return "mp4" if mp4_available() else "gif"


class Progress:
    """Progress on the terminal: one line rewritten in place on a terminal, a line per quarter otherwise."""

    def __init__(self, out=None) -> None:
        self.out = out if out is not None else sys.stderr
        self.tty = bool(getattr(self.out, "isatty", lambda: False)())
        self._last_quarter = -1
        self._open = False

    def say(self, text: str) -> None:
        try:
            if self._open and self.tty:
                self.out.write("\n")
            self.out.write(text + "\n")
            self.out.flush()
            self._open = False
        except (OSError, ValueError):  # a closed terminal must not stop a recording
            pass

    def fraction(self, text: str, done: int, total: int) -> None:
        quarter = 4 * done // max(total, 1)
        try:
            if self.tty:
                self.out.write(f"\r{text} {done}/{total} ({100 * done // max(total, 1)} %)")
                self._open = True
                if done >= total:
                    self.out.write("\n")
                    self._open = False
                self.out.flush()
            elif quarter != self._last_quarter or done >= total:
                self._last_quarter = quarter
                self.out.write(f"{text} {done}/{total} ({100 * done // max(total, 1)} %)\n")
                self.out.flush()
        except (OSError, ValueError):
            pass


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
        import imageio_ffmpeg  # noqa: F401, PLC0415 - optional: may be missing (only whether it is there)
    except ImportError:
        return False
    return True


class Recorder:
    """Records frames of a surface to ``path`` (``.gif`` or ``.mp4``) at ``fps`` frames per second."""

    def __init__(self, path: str | os.PathLike, fps: float = 20.0, max_width: int = 960,
                 max_seconds: float = 60.0, max_bytes: int | None = GIF_MAX_BYTES,
                 progress: Progress | Callable | bool | None = True) -> None:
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
        self.max_bytes = max_bytes  # the GIF's budget (None: no limit)
        self.progress = Progress() if progress is True else progress or None
        self.colours = GIF_COLOURS
        self.plan: dict = {}  # how the GIF was fitted: frame step, scale, estimated and written bytes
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
                import imageio.v2 as iio  # noqa: PLC0415 - heavy: imageio

                self._writer = iio.get_writer(str(self._tmp), format="FFMPEG", fps=self.fps, codec="libx264",
                                              quality=MP4_QUALITY, macro_block_size=2, pixelformat="yuv420p")

            self._writer.append_data(np.frombuffer(raw, np.uint8).reshape(self._size[1], self._size[0], 3))
        self.frames += 1
        every = max(1, int(round(PROGRESS_EVERY_S * self.fps)))
        if self.progress is not None and self.frames % every == 0:
            self.progress.say(f"recording {self.path.name}: {self.frames / self.fps:.0f} s of video "
                              f"({self.frames} frames)")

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
        if not self._gif:
            return
        plan = self.plan = self._fit()
        keep = range(0, len(self._gif), plan["step"])
        total = len(keep)
        label = f"writing {self.path.name}"
        if self.progress is not None:
            self.progress.say(f"{label}: {total} of {len(self._gif)} frames at {plan['size'][0]}x{plan['size'][1]}, "
                              f"{self.fps / plan['step']:.3g} frames a second")

        def frames():
            for i, img in enumerate(self._indexed(keep, plan["size"], plan["palette"])):
                if self.progress is not None:
                    self.progress.fraction(label, i + 1, total)
                yield img

        with open(self._tmp, "wb") as f:
            _save_gif(frames(), f, 1000.0 * plan["step"] / self.fps)
        plan["bytes"] = self._tmp.stat().st_size
        os.replace(self._tmp, self.path)
        self._gif = []
        if self.progress is not None:
            self.progress.say(f"wrote {self.path} ({plan['bytes'] / 1e6:.1f} MB)")

    # -------------------------------------------------------------- fitting a GIF to its budget
    def _rgb(self, i: int):
        from PIL import Image  # noqa: PLC0415 - heavy: PIL

        return Image.frombytes("RGB", self._size, zlib.decompress(self._gif[i]))

    def _palette(self):
        """One palette of ``colours`` colours for the whole recording, from frames spread over it (index 255:
        unchanged)."""
        from PIL import Image  # noqa: PLC0415 - heavy: PIL

        n = len(self._gif)
        picks = sorted({int(round(k * (n - 1) / 7)) for k in range(8)}) if n > 1 else [0]
        w, h = self._size
        small = [self._rgb(i).resize((max(1, w // 2), max(1, h // 2)), Image.Resampling.NEAREST) for i in picks]
        mosaic = Image.new("RGB", (small[0].width, small[0].height * len(small)))
        for k, img in enumerate(small):
            mosaic.paste(img, (0, k * img.height))
        pal = mosaic.quantize(colors=self.colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        colours = (pal.getpalette() or [])[: self.colours * 3]
        colours += [0] * (256 * 3 - len(colours))
        out = Image.new("P", (1, 1))
        out.putpalette(colours)
        return out

    def _indexed(self, keep, size, palette):
        """The kept frames as palette images, each pixel that did not change since the last one transparent."""
        from PIL import Image  # noqa: PLC0415 - heavy: PIL

        prev = None
        colours = palette.getpalette()
        for i in keep:
            img = self._rgb(i)
            if img.size != tuple(size):
                img = img.resize(size, Image.Resampling.BILINEAR)
            idx = np.asarray(img.quantize(palette=palette, dither=Image.Dither.NONE))
            out = idx
            if prev is not None:
                out = idx.copy()
                out[idx == prev] = TRANSPARENT
            prev = idx
            frame = Image.fromarray(out, "P")
            frame.putpalette(colours)
            yield frame

    def _estimate(self, step: int, size, palette) -> int:
        """Bytes the GIF would take with every ``step``-th frame at ``size``, from 3 runs of 6 frames encoded."""
        n = len(self._gif)
        kept = len(range(0, n, step))
        if kept <= 12:
            buf = io.BytesIO()
            _save_gif(self._indexed(range(0, n, step), size, palette), buf, 1000.0 * step / self.fps)
            return buf.tell()
        first = io.BytesIO()
        _save_gif(self._indexed([0], size, palette), first, 100)
        delta = 0
        for start in (kept // 6, kept // 2, 5 * kept // 6):  # each run: one key frame, then 5 changes
            frames = [min(n - 1, (start + k) * step) for k in range(6)]
            one, run = io.BytesIO(), io.BytesIO()
            _save_gif(self._indexed(frames[:1], size, palette), one, 100)
            _save_gif(self._indexed(frames, size, palette), run, 100)
            delta += (run.tell() - one.tell()) / 5
        return int(first.tell() + (kept - 1) * delta / 3)

    def _fit(self) -> dict:
        """Frame step and size that fit ``max_bytes``: every frame, then every second (down to 8 frames a second),
        then smaller pictures at that rate."""
        w, h = self._size
        palette = self._palette()
        steps = [s for s in (1, 2, 3, 4) if s == 1 or self.fps / s >= GIF_MIN_FPS - 1e-9]
        plan = {"step": 1, "size": (w, h), "palette": palette, "estimate": None}
        if self.max_bytes is None:
            return plan
        # full size at every frame rate first (the HUD's text stays readable), then smaller at the lowest rate
        tries = [(1.0, step) for step in steps] + [(f, steps[-1]) for f in (0.9, 0.8, 0.75, 0.7, 0.67, 0.6, 0.5, 0.4)
                                                   if w * f >= GIF_MIN_WIDTH]
        for scale, step in tries:
            size = (max(2, int(round(w * scale))), max(2, int(round(h * scale))))
            estimate = self._estimate(step, size, palette)
            plan = {"step": step, "size": size, "palette": palette, "estimate": estimate}
            if estimate <= self.max_bytes:
                return plan
        return plan  # the smallest there is: a recording longer than the budget allows is still written


def _save_gif(frames, fp, duration_ms: float) -> None:
    it = iter(frames)
    first = next(it)
    first.save(fp, format="GIF", save_all=True, append_images=it, duration=int(round(duration_ms)), loop=0,
               optimize=False, disposal=1, transparency=TRANSPARENT)
