"""The Blocksworld scene: cubes on a table with named positions, restacked by Panda arms.

Layout: the stack positions (``t1..tk``) form a row 0.42 m in front of the arm, the interim
positions (``p1..p6``) a second row at 0.60 m, 0.12 m apart, each marked on the table. The
IPC form has no named positions, so it gets unnamed slots (``slot1``...) and ``place(x,
"table")`` uses the first free one. ``pick(block)`` and ``place(block, target)`` run the
phases approach, descend, grasp, lift, move, lower, release, retreat; after each place the
scene checks that the cube landed where it was put and that nothing else moved (a toppled
stack is an execution failure at that step). ``read_back`` turns the cube poses into PDDL
facts with no help from the plan.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from nsplan.model import Atom, Task
from nsplan.robot import Call
from nsplan.sim.arm import Arm
from nsplan.sim.camera import Camera
from nsplan.sim.world import ExecutionFailure, World

SIZE = 0.05  # cube edge, metres
ROW_STACK_X = 0.42
ROW_INTERIM_X = 0.60
SPACING = 0.12
TILT_LIMIT_DEG = 15.0
MOVED_LIMIT = 0.015
CLEARANCE = 0.04  # free space kept between a moving hand or held cube and the cubes below
CORRIDOR = 0.09  # half-width of the strip a moving hand sweeps (hand plus a cube)

COLOURS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("red", (0.85, 0.15, 0.15)),
    ("green", (0.15, 0.7, 0.2)),
    ("blue", (0.15, 0.35, 0.9)),
    ("yellow", (0.95, 0.85, 0.1)),
    ("orange", (0.95, 0.5, 0.1)),
    ("purple", (0.6, 0.25, 0.75)),
    ("cyan", (0.1, 0.8, 0.85)),
    ("pink", (0.95, 0.5, 0.7)),
    ("brown", (0.55, 0.35, 0.2)),
    ("grey", (0.55, 0.55, 0.55)),
)


def _number(name: str) -> tuple[str, int, str]:
    digits = "".join(c for c in name if c.isdigit())
    return (name.rstrip("0123456789"), int(digits) if digits else 0, name)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Return the distance from point ``p`` to the segment ``a``-``b`` (in the plane)."""
    d = b - a
    length = float(d @ d)
    t = 0.0 if length < 1e-12 else min(1.0, max(0.0, float((p - a) @ d) / length))
    return float(np.linalg.norm(p - (a + t * d)))


def layout(names: Sequence[str]) -> dict[str, tuple[float, float]]:
    """Place positions in two rows: ``t*`` in front, the rest behind, centred on y = 0."""
    front = sorted((n for n in names if n.startswith("t")), key=_number)
    back = sorted((n for n in names if not n.startswith("t")), key=_number)
    if not front:  # unnamed slots: split evenly
        front, back = back[: (len(back) + 1) // 2], back[(len(back) + 1) // 2 :]
    out: dict[str, tuple[float, float]] = {}
    for row, x in ((front, ROW_STACK_X), (back, ROW_INTERIM_X)):
        for i, name in enumerate(row):
            out[name] = (x, ((len(row) - 1) / 2 - i) * SPACING)  # t1, p1 on the left
    return out


class BlocksScene:
    """Blocksworld-new (named positions) or IPC Blocksworld (unnamed slots) on one table."""

    def __init__(
        self,
        world: World,
        task: Task,
        arms: int = 1,
        positions: Mapping[str, tuple[float, float]] | None = None,
    ) -> None:
        self.world = world
        self.task = task
        pb, cid = world.pb, world.client
        # The IPC-2000 form is untyped (every object is a block); the typed ones say ``block``.
        types = task.objects_of_type
        self.blocks = tuple(types.get("block") or types.get("object", ()))
        self.named = bool(task.objects_of_type.get("position", ()))
        init = task.init
        if self.named:
            names = list(task.objects_of_type["position"])
        else:
            names = [f"slot{i}" for i in range(1, len(self.blocks) + 3)]
        self.positions = dict(layout(names))
        if positions:
            self.positions.update(positions)
        self.arms = [Arm(world, "arm1", (0.0, 0.0, 0.0), 0.0)]
        if arms == 2:
            self.arms.append(Arm(world, "arm2", (1.04, 0.0, 0.0), math.pi))
        self.colour = {b: COLOURS[i % len(COLOURS)] for i, b in enumerate(self.blocks)}
        table = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=[0.2, 0.46, 0.001],
            rgbaColor=[0.82, 0.7, 0.52, 1],
            physicsClientId=cid,
        )
        pb.createMultiBody(0, -1, table, [0.51, 0.0, -0.0009], physicsClientId=cid)
        for _, (x, y) in sorted(self.positions.items()):
            vis = pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=[SIZE * 0.75, SIZE * 0.75, 0.0005],
                rgbaColor=[0.55, 0.55, 0.6, 1],
                physicsClientId=cid,
            )
            pb.createMultiBody(0, -1, vis, [x, y, 0.0005], physicsClientId=cid)
        self.body: dict[str, int] = {}
        on_table: dict[str, str] = {}
        below: dict[str, str] = {}
        slots = iter(names)
        for pred, args in sorted(init):
            if pred == "on-table":
                on_table[args[0]] = args[1]
            elif pred == "ontable":
                on_table[args[0]] = next(slots)
            elif pred == "on":
                below[args[0]] = args[1]
        for block in self.blocks:
            x, y, level = self._initial_place(block, on_table, below)
            col = pb.createCollisionShape(
                pb.GEOM_BOX, halfExtents=[SIZE / 2] * 3, physicsClientId=cid
            )
            vis = pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=[SIZE / 2] * 3,
                rgbaColor=[*self.colour[block][1], 1],
                physicsClientId=cid,
            )
            z = SIZE / 2 + level * SIZE + 0.0005 * level
            body = pb.createMultiBody(0.1, col, vis, [x, y, z], physicsClientId=cid)
            pb.changeDynamics(body, -1, lateralFriction=0.9, physicsClientId=cid)
            self.body[block] = body
        self.held: tuple[str, Arm] | None = None
        world.camera = Camera.orbit(pb, (0.42, 0.0, 0.16), 0.9, 115.0, -35.0, world.render.size)
        world.labels = self.labels
        world.step(60)  # let the cubes settle onto the table

    def _initial_place(
        self, block: str, on_table: Mapping[str, str], below: Mapping[str, str]
    ) -> tuple[float, float, int]:
        level, cur = 0, block
        while cur in below:
            cur, level = below[cur], level + 1
        if cur not in on_table:
            raise ExecutionFailure(f"block {block} is neither on the table nor on a block")
        x, y = self.positions[on_table[cur]]
        return x, y, level

    def park(self) -> None:
        """Move every arm back to its starting pose, clear of the table."""
        for arm in self.arms:
            self._park(arm)

    def _park(self, arm: Arm) -> None:
        """Rise to the home height where the hand is, then go home."""
        here = arm.hand_position()
        top = max(float(here[2]), float(arm.home[2]))
        if top > here[2] + 0.002:
            arm.move_to((here[0], here[1], top), "the rise before parking")
        arm.park()

    # -- what the cameras see ----------------------------------------------------------
    def top_camera(self, size: tuple[int, int]) -> Camera:
        """Return the top-down camera over the table (image up = away from the arm)."""
        return Camera.top_down(self.world.pb, (0.51, 0.0), 0.9, size)

    def bodies(self) -> dict[int, str]:
        """Map every cube's body id to its block name (for segmentation boxes)."""
        return {body: block for block, body in self.body.items()}

    def labels(self) -> list[tuple[Sequence[float], str]]:
        """Label each cube on its top face and each position in front of its marker."""
        out: list[tuple[Sequence[float], str]] = []
        if self.named:
            out += [((x - 0.055, y, 0.0), n) for n, (x, y) in sorted(self.positions.items())]
        cubes = sorted((tuple(self._pos(b)), b) for b in self.blocks)
        for (x, y, z), block in sorted(cubes, key=lambda c: c[0][2]):  # upper labels on top
            out.append(((x, y - 0.045, z + SIZE / 2), block))
        return out

    # -- poses ---------------------------------------------------------------------------
    def _pos(self, block: str) -> np.ndarray:
        pos, _ = self.world.pb.getBasePositionAndOrientation(
            self.body[block], physicsClientId=self.world.client
        )
        return np.asarray(pos, dtype=float)

    def _tilt_deg(self, block: str) -> float:
        _, orn = self.world.pb.getBasePositionAndOrientation(
            self.body[block], physicsClientId=self.world.client
        )
        m = self.world.pb.getMatrixFromQuaternion(orn)
        return math.degrees(math.acos(max(-1.0, min(1.0, abs(m[8])))))

    def _travel_height(
        self, start: Sequence[float] | np.ndarray, end: Sequence[float], held: str | None
    ) -> float:
        """Return the lowest hand height that clears every cube near the straight xy path.

        Only cubes within ``CORRIDOR`` of the segment count, so a tall stack on one side of
        the table does not force every move up to heights the arm cannot reach.
        """
        a, b = np.asarray(start[:2], dtype=float), np.asarray(end[:2], dtype=float)
        top = 0.0
        for block in self.blocks:
            if block == held:
                continue
            p = self._pos(block)
            if _segment_distance(p[:2], a, b) < CORRIDOR:
                top = max(top, float(p[2]) + SIZE / 2)
        return top + SIZE / 2 + CLEARANCE + (SIZE / 2 if held else 0.0)

    def _travel(self, arm: Arm, x: float, y: float, held: str | None, what: str) -> None:
        """Rise as far as needed, then move level to above ``(x, y)``."""
        here = arm.hand_position()
        height = max(float(here[2]), self._travel_height(here, (x, y), held))
        if height > here[2] + 0.002:
            arm.move_to((here[0], here[1], height), f"the rise before {what}")
        arm.move_to((x, y, height), what)

    def _arm_for(self, points: Sequence[Sequence[float]]) -> Arm:
        """Choose the arm whose farthest reach to ``points`` (pick, then place) is shortest."""

        def worst(arm: Arm) -> float:
            return max(math.hypot(arm.base[0] - p[0], arm.base[1] - p[1]) for p in points)

        return min(self.arms, key=worst)

    # -- primitives ----------------------------------------------------------------------
    def execute(self, call: Call, following: Call | None = None) -> None:
        """Carry out ``pick(block)`` or ``place(block, target)``.

        ``following`` is the next call: with two arms, a pick goes to the arm that also
        reaches the place that follows it.
        """
        name, args = call
        if name == "pick":
            place = None
            if following is not None and following[0] == "place" and following[1][0] == args[0]:
                place = following[1][1]
            self._pick(args[0], place)
        elif name == "place":
            self._place(args[0], args[1])
        else:
            raise ExecutionFailure(f"the blocks scene has no primitive {name!r}")

    def _pick(self, block: str, place: str | None) -> None:
        if self.held is not None:
            raise ExecutionFailure(f"cannot pick {block}: already holding {self.held[0]}")
        x, y, z = self._pos(block)
        points = [(x, y)]
        if place is not None and len(self.arms) > 1:
            points.append(self._target(place)[:2])
        arm = self._arm_for(points)
        self._travel(arm, x, y, None, f"the approach above {block}")
        arm.move_to((x, y, z + 0.05), f"the pre-grasp above {block}")
        arm.move_to((x, y, z), f"the grasp of {block}")
        arm.grasp(self.body[block], SIZE / 2, tolerance=0.012)
        arm.move_to((x, y, z + SIZE + CLEARANCE), f"the lift of {block}")
        if float(np.linalg.norm(self._pos(block) - arm.hand_position())) > 0.015:
            raise ExecutionFailure(f"dropped {block} while lifting it")
        self.held = (block, arm)

    def _target(self, target: str) -> tuple[float, float, float]:
        """Return the xy of ``target`` and the height of the surface a cube would sit on."""
        if target in self.body:
            x, y, z = self._pos(target)
            return x, y, z + SIZE / 2
        if target == "table":
            occupied = {self._at_position(b) for b in self.blocks}
            free = [n for n in sorted(self.positions, key=_number) if n not in occupied]
            if not free:
                raise ExecutionFailure("no free place on the table")
            target = free[0]
        if target not in self.positions:
            raise ExecutionFailure(f"unknown place {target!r}")
        x, y = self.positions[target]
        return x, y, 0.0

    def _place(self, block: str, target: str) -> None:
        if self.held is None or self.held[0] != block:
            raise ExecutionFailure(f"cannot place {block}: it is not held")
        arm = self.held[1]
        others = {b: self._pos(b) for b in self.blocks if b != block}
        x, y, surface = self._target(target)
        self._travel(arm, x, y, block, f"the carry to {target}")
        arm.move_to((x, y, surface + SIZE / 2 + 0.03), f"the approach to {target}")
        arm.move_to((x, y, surface + SIZE / 2 + 0.003), f"the lowering onto {target}")
        arm.release()
        self.held = None
        self.world.step(72)  # let it settle
        arm.move_to((x, y, surface + SIZE + CLEARANCE), f"the retreat from {target}")
        if len(self.arms) > 1:  # an idle arm must not hover where the other one works
            self._park(arm)
        here = self._pos(block)
        miss = float(np.hypot(here[0] - x, here[1] - y))
        if miss > SIZE / 3 or abs(here[2] - (surface + SIZE / 2)) > SIZE / 4:
            raise ExecutionFailure(f"{block} did not land on {target} (off by {miss * 100:.1f} cm)")
        if self._tilt_deg(block) > TILT_LIMIT_DEG:
            raise ExecutionFailure(f"{block} toppled when placed on {target}")
        for other, before in others.items():
            moved = float(np.linalg.norm(self._pos(other) - before))
            if moved > MOVED_LIMIT:
                raise ExecutionFailure(
                    f"placing {block} on {target} knocked {other} ({moved * 100:.1f} cm)"
                )

    # -- reading the world back ----------------------------------------------------------
    def _at_position(self, block: str) -> str | None:
        x, y, z = self._pos(block)
        if abs(z - SIZE / 2) > SIZE / 4 or self._tilt_deg(block) > TILT_LIMIT_DEG:
            return None
        for name, (px, py) in self.positions.items():
            if math.hypot(x - px, y - py) < SIZE / 2:
                return name
        return "?"  # on the table, but not at a named position

    def read_back(self) -> frozenset[Atom]:
        """Read PDDL facts from the cube poses and the arms' grasps."""
        facts: set[Atom] = set()
        held = {self.held[0]} if self.held is not None else set()
        covered: set[str] = set()
        occupied: set[str] = set()
        for block in self.blocks:
            if block in held:
                facts.add(("holding", (block,)))
                continue
            place = self._at_position(block)
            if place is not None:
                if self.named and place != "?":
                    facts.add(("on-table", (block, place)))
                elif not self.named:
                    facts.add(("ontable", (block,)))
                occupied.add(place)
                continue
            x, y, z = self._pos(block)
            for lower in self.blocks:
                if lower == block or lower in held:
                    continue
                lx, ly, lz = self._pos(lower)
                if math.hypot(x - lx, y - ly) < SIZE / 2 and abs(z - lz - SIZE) < SIZE / 4:
                    if self._tilt_deg(block) <= TILT_LIMIT_DEG:
                        facts.add(("on", (block, lower)))
                        covered.add(lower)
        for block in self.blocks:
            if block not in covered and block not in held:
                facts.add(("clear", (block,)))
        if self.named:
            for name in self.positions:
                if name not in occupied and name in self.task.objects:
                    facts.add(("clear-table", (name,)))
        if not held:
            facts.add(("hand-empty" if self.named else "handempty", ()))
        return frozenset(facts)

    def describe(self, facts: frozenset[Atom]) -> str:
        """Describe the scene as the simulator's ground truth, one sentence per fact group."""
        lines = []
        for block in self.blocks:
            colour = self.colour[block][0]
            where = "somewhere the read-back cannot name"
            for pred, args in sorted(facts):
                if args and args[0] == block:
                    if pred == "on-table":
                        where = f"stands on the table at position {args[1]}"
                    elif pred == "ontable":
                        where = "stands on the table"
                    elif pred == "on":
                        where = f"is on block {args[1]}"
                    elif pred == "holding":
                        where = "is held by the arm"
            lines.append(f"Block {block} ({colour} cube) {where}.")
        clear = sorted(a[1][0] for a in facts if a[0] == "clear")
        lines.append(f"Nothing is on block(s) {', '.join(clear)}." if clear else "")
        free = sorted((a[1][0] for a in facts if a[0] == "clear-table"), key=_number)
        if free:
            lines.append(f"Positions {', '.join(free)} are empty.")
        arms = "arm is" if len(self.arms) == 1 else "arms are"
        lines.append(f"The {arms} empty." if self.held is None else "")
        return " ".join(line for line in lines if line)
