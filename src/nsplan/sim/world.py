"""A headless PyBullet world that steps physics, records frames and enforces a step time limit.

One ``World`` owns one ``p.DIRECT`` client (no display, no GPU). Every physics step goes
through ``World.step``, which is where the per-step wall-clock limit is checked and where
video frames are taken at a fixed simulated frame rate, so no scene can hang a run or
forget to record.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from nsplan.sim._pb import pybullet, pybullet_data_path
from nsplan.sim.camera import Camera, Image, draw_labels

#: Physics rate: PyBullet's default and what its robot models are tuned for.
PHYSICS_HZ = 240


class ExecutionFailure(Exception):
    """A primitive could not be carried out physically; caught by ``simulate``."""


class StepTimeout(ExecutionFailure):
    """A primitive exceeded its wall-clock limit."""


@dataclass(frozen=True, slots=True)
class RenderSettings:
    """What to record: video on or off, its frame rate and size."""

    video: bool = True
    fps: float = 12.0
    size: tuple[int, int] = (480, 360)


class World:
    """A PyBullet client with gravity, a floor, a camera and a frame recorder.

    Mutable on purpose, unlike nsplan's values: it owns a physics client and its clock.
    """

    def __init__(
        self,
        render: RenderSettings,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.pb = pybullet()
        self.client: int = self.pb.connect(self.pb.DIRECT)
        self.pb.setAdditionalSearchPath(pybullet_data_path(), physicsClientId=self.client)
        self.pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self.pb.setTimeStep(1.0 / PHYSICS_HZ, physicsClientId=self.client)
        # The floor collides but is not drawn: TinyRenderer's time grows with the pixels each
        # shape covers, and an endless textured plane doubled the cost of every frame.
        floor = self.pb.createCollisionShape(self.pb.GEOM_PLANE, physicsClientId=self.client)
        body = self.pb.createMultiBody(0, floor, -1, [0, 0, 0], physicsClientId=self.client)
        # A body without a visual shape is drawn from its collision shape: hide it.
        self.pb.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
        self.render = render
        self.camera: Camera | None = None
        self.labels: Callable[[], Sequence[tuple[Sequence[float], str]]] = lambda: ()
        self.frames: list[Image] = []
        self.sim_time = 0.0
        self.steps = 0
        self._clock = clock
        self._next_frame = 0.0
        self._deadline: float | None = None
        self._limit_s = 0.0

    # -- time limits -------------------------------------------------------------------
    def start_primitive(self, limit_s: float) -> None:
        """Start the wall-clock budget of one primitive."""
        self._limit_s = limit_s
        self._deadline = self._clock() + limit_s

    def stop_primitive(self) -> None:
        """End the current primitive's budget (scene set-up and perception have none)."""
        self._deadline = None

    def _check_deadline(self) -> None:
        if self._deadline is not None and self._clock() > self._deadline:
            raise StepTimeout(f"step exceeded its time limit of {self._limit_s:g} s")

    # -- stepping and recording --------------------------------------------------------
    def step(self, count: int = 1) -> None:
        """Advance physics by ``count`` steps, recording frames when due."""
        for _ in range(count):
            self._check_deadline()
            self.pb.stepSimulation(physicsClientId=self.client)
            self.steps += 1
            self.sim_time = self.steps / PHYSICS_HZ
            if self.render.video and self.sim_time + 1e-9 >= self._next_frame:
                self.frames.append(self.snapshot())
                self._next_frame += 1.0 / self.render.fps

    def snapshot(self, camera: Camera | None = None, labels: bool = True) -> Image:
        """Render the current scene with its labels (the video camera by default)."""
        cam = camera if camera is not None else self.camera
        if cam is None:
            return np.zeros((1, 1, 3), dtype=np.uint8)
        rgb, _ = cam.render(self.pb, self.client)
        return self.with_labels(rgb, cam) if labels else rgb

    def with_labels(self, rgb: Image, cam: Camera) -> Image:
        """Draw the scene's labels on an image taken by ``cam``."""
        placed = []
        for point, text in self.labels():
            pixel = cam.project(point)
            if pixel is not None:
                placed.append((pixel, text))
        return draw_labels(rgb, placed)

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self.client >= 0:
            self.pb.disconnect(physicsClientId=self.client)
            self.client = -1
