"""Write images and the run's video: PNG via Pillow, MP4 via imageio-ffmpeg, else a GIF."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nsplan.sim.camera import Image


def write_png(path: Path, rgb: Image) -> None:
    """Write one RGB image as PNG."""
    from PIL import Image as PILImage

    PILImage.fromarray(rgb).save(path, optimize=True)


def write_video(out_dir: Path, frames: Sequence[Image], fps: float) -> str:
    """Write ``run.mp4`` (H.264 through the ffmpeg binary in imageio-ffmpeg's wheel).

    Falls back to ``run.gif`` with Pillow when imageio or its ffmpeg is unavailable, so a
    machine without them still gets a video. Returns the file name written.
    """
    try:
        import imageio.v2 as imageio

        path = out_dir / "run.mp4"
        writer: Any = imageio.get_writer(
            path, fps=fps, codec="libx264", quality=6, macro_block_size=4, ffmpeg_log_level="error"
        )
        with writer:
            for frame in frames:
                writer.append_data(frame)
        return path.name
    except (ImportError, RuntimeError, OSError):
        from PIL import Image as PILImage

        path = out_dir / "run.gif"
        images = [PILImage.fromarray(f) for f in frames]
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
        )
        return path.name


def key_frame_indices(count: int, wanted: int = 4) -> list[int]:
    """Pick ``wanted`` evenly spread frame indices, always the first and the last."""
    if count <= wanted:
        return list(range(count))
    return sorted({round(i * (count - 1) / (wanted - 1)) for i in range(wanted)})
