"""Videos of rollouts: frames to an animated GIF (Pillow) or an MP4 (imageio with imageio-ffmpeg
or PyAV), at real-time speed, written atomically; a format that cannot be written here raises
:class:`VideoError` naming what to install."""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Sequence

import numpy as np

__all__ = ["VideoError", "mp4_backend", "check_output", "write_video", "titled"]


class VideoError(Exception):
    """A video that cannot be written (a one-line reason)."""


def mp4_backend() -> str | None:
    """imageio's MP4 plugin here: ``"ffmpeg"`` (imageio-ffmpeg), ``"pyav"`` (av) or None."""
    if importlib.util.find_spec("imageio") is None:
        return None
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        return "ffmpeg"
    if importlib.util.find_spec("av") is not None:
        return "pyav"
    return None


def check_output(path: str) -> str:
    """The format of ``path`` ("gif" or "mp4"); raises VideoError if it cannot be written."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        if importlib.util.find_spec("PIL") is None:
            raise VideoError("writing a GIF needs Pillow (pip install pillow)")
        return "gif"
    if ext == ".mp4":
        if mp4_backend() is None:
            raise VideoError("no MP4 encoder: imageio needs imageio-ffmpeg (pip install "
                             "imageio-ffmpeg) or PyAV (pip install av); write a GIF instead "
                             "(--out FILE.gif)")
        return "mp4"
    raise VideoError(f"--out {path}: the video must be a .gif or an .mp4 file")


def titled(frames: Sequence[np.ndarray], title: Sequence[str]) -> list[np.ndarray]:
    """The frames (H, W, 3) uint8 with ``title``'s lines written in white on a dark band across
    their top (Pillow's default font; the frames keep their size)."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default()
    out = []
    for frame in frames:
        image = Image.fromarray(np.asarray(frame, dtype=np.uint8)).convert("RGB")
        draw = ImageDraw.Draw(image)
        line_h = 12
        draw.rectangle([0, 0, image.width, 4 + line_h * len(title)], fill=(20, 20, 20))
        for k, line in enumerate(title):
            draw.text((4, 2 + line_h * k), line, fill=(255, 255, 255), font=font)
        out.append(np.asarray(image))
    return out


def write_video(frames: Sequence[np.ndarray], path: str, frame_dt: float,
                title: Sequence[str] = ()) -> None:
    """Write ``frames`` at real-time speed (one per ``frame_dt`` s), atomically; ``title``'s
    lines are drawn across the top of every frame (:func:`titled`) and, in a GIF, kept as its
    comment."""
    kind = check_output(path)
    if not frames:
        raise VideoError("no frames to write")
    if title:
        frames = titled(frames, title)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, f".{os.path.basename(path)}.tmp-{os.getpid()}.{kind}")
    try:
        if kind == "gif":
            from PIL import Image
            images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=max(20, int(round(1000 * frame_dt))), loop=0,
                           comment="\n".join(title).encode("utf-8"))
        else:
            import imageio.v2 as iio
            fps = 1.0 / frame_dt
            if mp4_backend() == "ffmpeg":
                iio.mimwrite(tmp, list(frames), format="FFMPEG", fps=fps)
            else:
                import imageio.v3 as iio3
                iio3.imwrite(tmp, np.stack(frames), plugin="pyav", codec="libx264",
                             fps=int(round(fps)))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
