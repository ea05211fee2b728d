"""The Gripper scene: rooms as coloured floor squares, box robots carrying sphere balls.

Kinematic (see ``nsplan.sim.kinematic``): robots and balls are rigid bodies moved along
paths, and which room a robot or ball is in, and which gripper holds which ball, are read
back from their poses. Both the IPC-1998 (untyped, one robot ``robby``) and the typed
gripper-new problems are drawn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from nsplan.model import Atom, Task
from nsplan.robot import Call
from nsplan.sim.camera import Camera
from nsplan.sim.kinematic import PALETTE, Bodies, Vec, task_static
from nsplan.sim.world import ExecutionFailure, World

__all__ = ["GripperScene"]


class GripperScene:
    """Four (or two) rooms as coloured floor squares; box robots carry sphere balls."""

    ROOM = 0.7

    def __init__(self, world: World, task: Task) -> None:
        self.world, self.task = world, task
        self.bodies_ = Bodies(world)
        self.ipc = "robot" not in task.objects_of_type
        init = task.init
        if self.ipc:
            self.rooms = sorted(a[1][0] for a in init if a[0] == "room")
            self.balls = sorted(a[1][0] for a in init if a[0] == "ball")
            grippers = sorted(a[1][0] for a in init if a[0] == "gripper")
            self.robots = ["robby"]
            self.grippers = {"robby": grippers}
            at_robot = {"robby": next(a[1][0] for a in init if a[0] == "at-robby")}
        else:
            self.rooms = list(task.objects_of_type["room"])
            self.balls = list(task.objects_of_type["ball"])
            self.robots = list(task.objects_of_type["robot"])
            self.grippers = {
                r: sorted(a[1][1] for a in init if a[0] == "has-gripper" and a[1][0] == r)
                for r in self.robots
            }
            at_robot = {a[1][0]: a[1][1] for a in init if a[0] == "at-robot"}
        cols = math.ceil(math.sqrt(len(self.rooms)))
        self.centre: dict[str, tuple[float, float]] = {}
        for i, room in enumerate(self.rooms):
            x, y = (i // cols) * (self.ROOM + 0.1), (i % cols) * (self.ROOM + 0.1)
            self.centre[room] = (x, y)
            self.bodies_.add(
                f"#{room}",
                "box",
                (self.ROOM / 2, self.ROOM / 2, 0.002),
                [0.6 + 0.1 * (i % 2), 0.6, 0.7 - 0.1 * (i % 3)],
                (x, y, 0.002),
            )
        for i, robot in enumerate(self.robots):
            self.bodies_.add(
                robot,
                "box",
                (0.08, 0.08, 0.06),
                PALETTE[i % len(PALETTE)],
                self._robot_spot(robot, at_robot[robot]),
            )
            for g in self.grippers[robot]:
                self.bodies_.add(
                    g, "box", (0.02, 0.02, 0.02), (0.2, 0.2, 0.2), self._gripper_spot(robot, g)
                )
        ball_room = {a[1][0]: a[1][1] for a in init if a[0] == "at"}
        for i, ball in enumerate(self.balls):
            self.bodies_.add(
                ball,
                "sphere",
                (0.035,),
                PALETTE[(i + 3) % len(PALETTE)],
                self._floor_spot(ball_room[ball], ball),
            )
        self.carried: dict[str, str] = {}  # gripper -> ball
        span = (cols - 1) * (self.ROOM + 0.1)
        world.camera = Camera.orbit(
            world.pb, (span / 2, span / 2, 0.0), 1.2 + span, 50.0, -55.0, world.render.size
        )
        world.labels = self.labels

    def _robot_index(self, robot: str) -> int:
        return self.robots.index(robot)

    def _robot_spot(self, robot: str, room: str) -> Vec:
        x, y = self.centre[room]
        k = self._robot_index(robot)
        return (x + 0.2 * (k // 2) - 0.1, y + 0.2 * (k % 2) - 0.1 + 0.12, 0.06)

    def _gripper_spot(self, robot: str, gripper: str, base: Sequence[float] | None = None) -> Vec:
        bx, by, _ = base if base is not None else self.bodies_.pos(robot)
        side = -1 if self.grippers[robot].index(gripper) == 0 else 1
        return (bx + 0.1 * side, by, 0.14)

    def _floor_spot(self, room: str, ball: str) -> Vec:
        x, y = self.centre[room]
        k = self.balls.index(ball)
        return (x - 0.25 + 0.1 * (k % 6), y - 0.25 + 0.08 * (k // 6), 0.035)

    def _room_of(self, point: Sequence[float] | np.ndarray) -> str | None:
        for room, (x, y) in self.centre.items():
            if abs(point[0] - x) <= self.ROOM / 2 and abs(point[1] - y) <= self.ROOM / 2:
                return room
        return None

    def _owner(self, gripper: str) -> str:
        return next(r for r, gs in self.grippers.items() if gripper in gs)

    def execute(self, call: Call, following: Call | None = None) -> None:
        """Carry out ``move``, ``pick`` or ``place``."""
        name, args = call
        if name == "move":
            robot, room = (args[0], args[1]) if len(args) == 2 else ("robby", args[0])
            start = tuple(self.bodies_.pos(robot))
            end = self._robot_spot(robot, room)
            moves: dict[str, tuple[Sequence[float], Sequence[float]]] = {robot: (start, end)}
            for g in self.grippers[robot]:
                moves[g] = (self._gripper_spot(robot, g), self._gripper_spot(robot, g, end))
                if g in self.carried:
                    ball = self.carried[g]
                    moves[ball] = (tuple(self.bodies_.pos(ball)), self._held_spot(robot, g, end))
            self.bodies_.move(moves, 1.0)
        elif name == "pick":
            ball, gripper = args
            robot = self._owner(gripper)
            if self._room_of(self.bodies_.pos(ball)) != self._room_of(self.bodies_.pos(robot)):
                raise ExecutionFailure(f"{ball} is not in {robot}'s room")
            if gripper in self.carried:
                raise ExecutionFailure(f"gripper {gripper} already holds {self.carried[gripper]}")
            self.bodies_.move(
                {ball: (tuple(self.bodies_.pos(ball)), self._held_spot(robot, gripper))}, 0.5
            )
            self.carried[gripper] = ball
        elif name == "place":
            ball, room = args
            holder = next((g for g, b in self.carried.items() if b == ball), None)
            if holder is None:
                raise ExecutionFailure(f"{ball} is not carried")
            gripper, robot = holder, self._owner(holder)
            if self._room_of(self.bodies_.pos(robot)) != room:
                raise ExecutionFailure(f"{robot} is not in {room}")
            self.bodies_.move(
                {ball: (tuple(self.bodies_.pos(ball)), self._floor_spot(room, ball))}, 0.5
            )
            del self.carried[gripper]
        else:
            raise ExecutionFailure(f"the gripper scene has no primitive {name!r}")

    def _held_spot(self, robot: str, gripper: str, base: Sequence[float] | None = None) -> Vec:
        x, y, _ = self._gripper_spot(robot, gripper, base)
        return (x, y, 0.19)

    def read_back(self) -> frozenset[Atom]:
        """Read rooms of robots and balls, and which gripper holds which ball, from poses."""
        facts: set[Atom] = set()
        for robot in self.robots:
            room = self._room_of(self.bodies_.pos(robot))
            if room is not None:
                facts.add(("at-robby", (room,)) if self.ipc else ("at-robot", (robot, room)))
        held: set[str] = set()
        for robot in self.robots:
            for g in self.grippers[robot]:
                gp = np.asarray(self._held_spot(robot, g))
                ball = next(
                    (b for b in self.balls if np.linalg.norm(self.bodies_.pos(b) - gp) < 0.03), None
                )
                if ball is None:
                    facts.add(("free", (g,)))
                else:
                    held.add(ball)
                    facts.add(("carry", (ball, g)) if self.ipc else ("carry", (g, ball)))
        for ball in self.balls:
            p = self.bodies_.pos(ball)
            room = self._room_of(p)
            if ball not in held and room is not None and p[2] < 0.05:
                facts.add(("at", (ball, room)))
        return frozenset(facts | (task_static(self.task)))

    def describe(self, facts: frozenset[Atom]) -> str:
        """Describe who and what is in which room."""
        parts = [f"{a[1][0]} is in {a[1][1]}" for a in sorted(facts) if a[0] in ("at", "at-robot")]
        parts += [f"robby is in {a[1][0]}" for a in sorted(facts) if a[0] == "at-robby"]
        return "; ".join(parts) + "."

    def labels(self) -> list[tuple[Sequence[float], str]]:
        """Label rooms, robots and balls."""
        out: list[tuple[Sequence[float], str]] = []
        out += [((x - self.ROOM / 2 + 0.05, y, 0.0), r) for r, (x, y) in self.centre.items()]
        out += [(tuple(self.bodies_.pos(r) + [0, 0, 0.09]), r) for r in self.robots]
        out += [(tuple(self.bodies_.pos(b) + [0, -0.07, 0.0]), b) for b in self.balls]
        return out

    def top_camera(self, size: tuple[int, int]) -> Camera:
        """Look down on all rooms."""
        xs = [c[0] for c in self.centre.values()]
        ys = [c[1] for c in self.centre.values()]
        return Camera.top_down(
            self.world.pb, ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2), 2.6, size
        )

    def bodies(self) -> dict[int, str]:
        """Map body ids of robots and balls to their names."""
        return {
            i: n
            for n, i in self.bodies_.ids.items()
            if not n.startswith("#") and n in (*self.robots, *self.balls)
        }

    def park(self) -> None:
        """Nothing to park: robots stay in their rooms."""
