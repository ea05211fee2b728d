"""The kinematic toolkit shared by the Gripper and Barman scenes: bodies moved along paths.

The issue allows these two domains a simpler simulation than Blocksworld's: robots, balls,
hands and containers are rigid bodies moved along interpolated paths (no arm dynamics), and
every primitive of the plan is shown as a motion. Positions are still read back from the
bodies' poses. The scenes live in ``nsplan.sim.gripper`` and ``nsplan.sim.barman``, and
``nsplan.sim.scenes`` picks one per domain; this module imports neither, so each scene
imports it and nothing imports a scene back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from nsplan.model import Atom, Task
from nsplan.sim.world import World

__all__ = ["PALETTE", "Bodies", "Vec", "task_static"]

Vec = tuple[float, float, float]
PALETTE = (
    (0.85, 0.2, 0.2),
    (0.2, 0.65, 0.25),
    (0.2, 0.4, 0.9),
    (0.95, 0.8, 0.15),
    (0.6, 0.3, 0.75),
    (0.1, 0.75, 0.8),
    (0.95, 0.55, 0.15),
    (0.9, 0.5, 0.7),
)


class Bodies:
    """Create and move static bodies of one world; moving steps physics so frames are taken."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.ids: dict[str, int] = {}

    def add(
        self, name: str, shape: str, size: Sequence[float], colour: Sequence[float], at: Vec
    ) -> None:
        pb, cid = self.world.pb, self.world.client
        rgba = [*colour, 1.0]
        if shape == "sphere":
            vis = pb.createVisualShape(
                pb.GEOM_SPHERE, radius=size[0], rgbaColor=rgba, physicsClientId=cid
            )
        elif shape == "cylinder":
            vis = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=size[0],
                length=size[1],
                rgbaColor=rgba,
                physicsClientId=cid,
            )
        else:
            vis = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=list(size), rgbaColor=rgba, physicsClientId=cid
            )
        self.ids[name] = pb.createMultiBody(0, -1, vis, list(at), physicsClientId=cid)

    def pos(self, name: str) -> np.ndarray:
        p, _ = self.world.pb.getBasePositionAndOrientation(
            self.ids[name], physicsClientId=self.world.client
        )
        return np.asarray(p, dtype=float)

    def put(self, name: str, at: Sequence[float], tilt: float = 0.0) -> None:
        orn = self.world.pb.getQuaternionFromEuler([tilt, 0.0, 0.0])
        self.world.pb.resetBasePositionAndOrientation(
            self.ids[name], list(at), orn, physicsClientId=self.world.client
        )

    def colour(self, name: str, rgb: Sequence[float]) -> None:
        self.world.pb.changeVisualShape(
            self.ids[name], -1, rgbaColor=[*rgb, 1.0], physicsClientId=self.world.client
        )

    def move(
        self,
        moves: dict[str, tuple[Sequence[float], Sequence[float]]],
        seconds: float,
        tilt: dict[str, float] | None = None,
    ) -> None:
        """Move several bodies together from start to end points over ``seconds``."""
        steps = max(4, int(seconds * 240))
        for i in range(1, steps + 1):
            s = i / steps
            s = s * s * (3 - 2 * s)
            for name, (a, b) in moves.items():
                point = (
                    np.asarray(a, dtype=float)
                    + (np.asarray(b, dtype=float) - np.asarray(a, dtype=float)) * s
                )
                self.put(name, point.tolist(), (tilt or {}).get(name, 0.0) * math.sin(math.pi * s))
            self.world.step()


def task_static(task: Task) -> frozenset[Atom]:
    """Return the task's static facts, which no simulation changes (types, recipes...)."""
    return task.static_facts
