"""Recordings people can send (issue 28, item 6): a GIF fitted to its byte budget, an MP4 by default where ffmpeg
is installed, and progress on the terminal while frames are taken and while the file is written."""

from __future__ import annotations

import io
import math
import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from coil_lab.app.recorder import GIF_MIN_FPS, Progress, Recorder, default_kind, mp4_available  # noqa: E402

W, H, FPS = 640, 360, 20.0


def scene(k: int) -> pygame.Surface:
    """A frame like the app's: a dark view whose grid scrolls with the camera, a moving car, a panel of text."""
    surf = pygame.Surface((W, H))
    surf.fill((22, 24, 30))
    for x in range(-(k % 40), W, 40):
        pygame.draw.line(surf, (48, 52, 62), (x, 0), (x, H))
    for y in range(-(k % 40), H, 40):
        pygame.draw.line(surf, (48, 52, 62), (0, y), (W, y))
    pygame.draw.circle(surf, (90, 96, 110), (W // 2, H // 2), 120, 30)
    cx, cy = W // 2 + int(120 * math.cos(k / 12)), H // 2 + int(120 * math.sin(k / 12))
    pygame.draw.rect(surf, (250, 120, 40), (cx - 8, cy - 5, 16, 10))
    pygame.draw.rect(surf, (30, 33, 40), (10, 10, 150, 60))
    pygame.draw.rect(surf, (200, 200, 210), (20, 20, (k * 7) % 120 + 10, 8))  # a changing figure in the HUD
    return surf


def record(path, frames: int = 100, **kw) -> Recorder:
    rec = Recorder(path, fps=FPS, max_width=W, max_seconds=0, **kw)
    for k in range(frames):
        rec.add(scene(k))
    rec.close()
    return rec


def decoded(path) -> list[np.ndarray]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(im)]


def source(k: int, size) -> np.ndarray:
    from PIL import Image

    img = Image.frombytes("RGB", (W, H), pygame.image.tobytes(scene(k), "RGB"))
    if img.size != tuple(size):
        img = img.resize(size, Image.Resampling.BILINEAR)
    return np.asarray(img).astype(int)


def test_a_gif_stores_what_changed_and_plays_back_every_frame_right(tmp_path):
    out = io.StringIO()
    rec = record(tmp_path / "all.gif", max_bytes=None, progress=Progress(out))
    assert rec.plan["step"] == 1 and rec.plan["size"] == (W, H)
    frames = decoded(tmp_path / "all.gif")
    assert len(frames) == 100
    for k in (0, 1, 37, 99):  # composited from the changes: no error builds up frame after frame
        assert np.abs(frames[k] - source(k, (W, H))).mean() < 3.0, k
    text = out.getvalue()
    assert "writing all.gif" in text and "100/100 (100 %)" in text and "wrote" in text and "MB)" in text


def test_a_gif_over_its_budget_drops_frames_then_shrinks_to_fit(tmp_path):
    full = record(tmp_path / "full.gif", max_bytes=None, progress=False)
    budget = int(full.plan["bytes"] / 3.5)  # more than dropping frames alone can save here
    rec = record(tmp_path / "fit.gif", max_bytes=budget, progress=False)
    size = (tmp_path / "fit.gif").stat().st_size
    assert size <= budget, (size, budget, rec.plan)
    assert rec.plan["step"] > 1 and FPS / rec.plan["step"] >= GIF_MIN_FPS
    assert rec.plan["size"][0] < W and rec.plan["size"][0] / rec.plan["size"][1] == pytest.approx(W / H, rel=0.01)
    assert rec.plan["estimate"] <= budget
    frames = decoded(tmp_path / "fit.gif")
    assert len(frames) == len(range(0, 100, rec.plan["step"]))
    assert frames[0].shape[:2] == (rec.plan["size"][1], rec.plan["size"][0])
    k = len(frames) // 2
    assert np.abs(frames[k] - source(k * rec.plan["step"], rec.plan["size"])).mean() < 4.0
    from PIL import Image

    with Image.open(tmp_path / "fit.gif") as im:  # dropped frames: each kept one shows for longer
        assert im.info["duration"] == pytest.approx(1000 * rec.plan["step"] / FPS, abs=10)


def test_taking_frames_prints_progress(tmp_path):
    out = io.StringIO()
    rec = Recorder(tmp_path / "p.gif", fps=FPS, max_width=W, max_seconds=0, progress=Progress(out))
    for k in range(int(11 * FPS)):
        rec.add(scene(k))
    lines = [line for line in out.getvalue().splitlines() if line.startswith("recording p.gif")]
    assert lines == ["recording p.gif: 5 s of video (100 frames)", "recording p.gif: 10 s of video (200 frames)"]
    rec._gif = []  # nothing to write


@pytest.mark.skipif(not mp4_available(), reason="imageio-ffmpeg is not installed")
def test_mp4_is_the_default_kind_and_records_a_playable_file(tmp_path):
    assert default_kind() == "mp4"
    rec = record(tmp_path / "run.mp4", frames=40, progress=False)
    path = tmp_path / "run.mp4"
    assert path.is_file() and not (tmp_path / "run.mp4.part.mp4").exists()
    import imageio.v2 as iio

    reader = iio.get_reader(str(path), format="FFMPEG")
    try:
        n = sum(1 for _ in reader)
        assert reader.get_meta_data()["fps"] == pytest.approx(FPS)
    finally:
        reader.close()
    assert n == rec.frames == 40
