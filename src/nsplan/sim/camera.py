"""Cameras on the CPU renderer: images, labels drawn in image space, boxes from segmentation.

PyBullet's TinyRenderer (``ER_TINY_RENDERER``) needs no GPU or display, but it draws no
debug text, so object labels are projected with the camera matrices and drawn on the image
with Pillow. Bounding boxes come from the segmentation mask, one per visible body, which is
what an open-vocabulary detector (the paper's Grounded-SAM) would hand the motion layer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

Image = NDArray[np.uint8]


@dataclass(frozen=True, slots=True)
class Camera:
    """A pinhole camera: PyBullet view and projection matrices and the image size."""

    view: tuple[float, ...]
    projection: tuple[float, ...]
    width: int
    height: int

    @classmethod
    def orbit(
        cls,
        pb: ModuleType,
        target: Sequence[float],
        distance: float,
        yaw: float,
        pitch: float,
        size: tuple[int, int],
    ) -> Camera:
        """Look at ``target`` from ``distance`` at ``yaw``/``pitch`` degrees (z up)."""
        view = pb.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0, 2)
        proj = pb.computeProjectionMatrixFOV(50, size[0] / size[1], 0.05, 5.0)
        return cls(tuple(view), tuple(proj), size[0], size[1])

    @classmethod
    def top_down(
        cls, pb: ModuleType, center: Sequence[float], height: float, size: tuple[int, int]
    ) -> Camera:
        """Look straight down at ``center`` from ``height`` metres, image up = world +x."""
        eye = [center[0], center[1], height]
        view = pb.computeViewMatrix(eye, [center[0], center[1], 0.0], [1.0, 0.0, 0.0])
        proj = pb.computeProjectionMatrixFOV(50, size[0] / size[1], 0.05, height + 1.0)
        return cls(tuple(view), tuple(proj), size[0], size[1])

    def render(self, pb: ModuleType, client: int) -> tuple[Image, NDArray[np.int32]]:
        """Render RGB and the segmentation mask (body unique ids, -1 for background)."""
        _, _, rgba, _, seg = pb.getCameraImage(
            self.width,
            self.height,
            list(self.view),
            list(self.projection),
            renderer=pb.ER_TINY_RENDERER,
            physicsClientId=client,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3]
        mask = np.asarray(seg, dtype=np.int32).reshape(self.height, self.width)
        return np.ascontiguousarray(rgb), mask

    def project(self, point: Sequence[float]) -> tuple[int, int] | None:
        """Return the pixel of a world point, or None if it is behind the camera."""
        view = np.asarray(self.view, dtype=float).reshape(4, 4).T
        proj = np.asarray(self.projection, dtype=float).reshape(4, 4).T
        clip = proj @ view @ np.array([point[0], point[1], point[2], 1.0])
        if clip[3] <= 1e-9:
            return None
        ndc = clip[:3] / clip[3]
        u = (ndc[0] + 1.0) / 2.0 * self.width
        v = (1.0 - ndc[1]) / 2.0 * self.height
        return int(round(u)), int(round(v))


def bounding_boxes(mask: NDArray[np.int32], bodies: Mapping[int, str]) -> list[dict[str, Any]]:
    """Return one pixel box per labelled body visible in ``mask``, sorted by label.

    Boxes are ``[x_min, y_min, x_max, y_max]`` (inclusive pixels, origin top-left) with the
    visible pixel count, the format detectors report.
    """
    out: list[dict[str, Any]] = []
    for body, label in bodies.items():
        ys, xs = np.nonzero(mask == body)
        if xs.size == 0:
            continue
        out.append(
            {
                "label": label,
                "bbox": [int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())],
                "pixels": int(xs.size),
            }
        )
    return sorted(out, key=lambda b: str(b["label"]))


def draw_labels(rgb: Image, labels: Sequence[tuple[tuple[int, int], str]]) -> Image:
    """Draw each text centred at its pixel, dark on a light box, so labels read on any colour."""
    from PIL import Image as PILImage
    from PIL import ImageDraw

    image = PILImage.fromarray(rgb)
    draw = ImageDraw.Draw(image)
    for (u, v), text in labels:
        left, top, right, bottom = draw.textbbox((0, 0), text)
        w, h = right - left, bottom - top
        x, y = u - w // 2, v - h // 2
        draw.rectangle((x - 2, y - 2, x + w + 2, y + h + 3), fill=(245, 245, 235))
        draw.text((x - left, y - top), text, fill=(20, 20, 20))
    return np.asarray(image, dtype=np.uint8)
