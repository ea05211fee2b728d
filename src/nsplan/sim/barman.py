"""The Barman scene: two hands move a shaker and shot glasses between the table and dispensers.

Kinematic (toolkit in ``nsplan.sim.kinematic``): the hands and containers are rigid bodies moved
along paths, and where a container is (on the table, at a hand) is read back from poses.
The drinks are a symbolic model kept by the scene: ``fill`` gives a shot its dispenser's
ingredient, ``pour`` moves the contents (into the shaker they accumulate portions), ``shake``
turns the shaker's two ingredients into the cocktail whose recipe (the task's static
``cocktail-part1/2`` facts) they make, ``empty`` and ``clean`` do what they say. A
container's colour shows what it holds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nsplan.model import Atom, Task
from nsplan.robot import Call
from nsplan.sim.camera import Camera
from nsplan.sim.kinematic import PALETTE, Bodies, task_static
from nsplan.sim.world import ExecutionFailure, World

CLEAN = (0.92, 0.92, 0.95)
DIRTY = (0.7, 0.7, 0.62)
HOLD_Z = 0.35


class BarmanScene:
    """A table with a row of containers, three dispensers behind them and two hands."""

    def __init__(self, world: World, task: Task) -> None:
        self.world, self.task = world, task
        self.b = Bodies(world)
        objs = task.objects_of_type
        self.shakers = list(objs.get("shaker", ()))
        self.shots = list(objs.get("shot", ()))
        self.containers = self.shakers + self.shots
        self.hands = list(objs.get("hand", ()))
        self.dispensers = list(objs.get("dispenser", ()))
        static = task.static_facts
        self.gives = {a[1][0]: a[1][1] for a in static if a[0] == "dispenses"}
        ingredients = sorted(objs.get("ingredient", ()))
        cocktails = sorted(objs.get("cocktail", ()))
        self.tint = {b: PALETTE[i % len(PALETTE)] for i, b in enumerate(ingredients + cocktails)}
        part1 = {a[1][0]: a[1][1] for a in static if a[0] == "cocktail-part1"}
        part2 = {a[1][0]: a[1][1] for a in static if a[0] == "cocktail-part2"}
        self.recipes = {
            frozenset((part1[c], part2[c])): c for c in cocktails if c in part1 and c in part2
        }
        self.levels = self._levels(static)
        self.b.add("#table", "box", (0.3, 0.9, 0.01), (0.82, 0.7, 0.52), (0.5, 0.0, 0.19))
        self.home: dict[str, tuple[float, float, float]] = {}
        for i, c in enumerate(self.containers):
            y = (len(self.containers) - 1) / 2 * 0.13 - i * 0.13
            size = (0.035, 0.1) if c in self.shakers else (0.025, 0.06)
            self.home[c] = (0.42, y, 0.2 + size[1] / 2)
            self.b.add(c, "cylinder", size, CLEAN, self.home[c])
        self.tap: dict[str, tuple[float, float, float]] = {}
        for i, d in enumerate(self.dispensers):
            y = (len(self.dispensers) - 1) / 2 * 0.3 - i * 0.3
            self.b.add(
                d,
                "box",
                (0.05, 0.05, 0.2),
                self.tint.get(self.gives.get(d, ""), (0.5, 0.5, 0.5)),
                (0.68, y, 0.4),
            )
            self.tap[d] = (0.58, y, 0.3)
        self.rest: dict[str, tuple[float, float, float]] = {}
        for i, h in enumerate(self.hands):
            y = 0.75 if i == 0 else -0.75
            self.rest[h] = (0.3, y, HOLD_Z)
            self.b.add(h, "box", (0.04, 0.04, 0.03), (0.25, 0.25, 0.3), self.rest[h])
        self.held: dict[str, str] = {}  # hand -> container
        self.contents: dict[str, list[str]] = {c: [] for c in self.containers}
        self.used: dict[str, set[str]] = {c: set() for c in self.containers}
        self.clean = {c: True for c in self.containers}
        self.shaked: dict[str, bool] = {s: False for s in self.shakers}
        self.portions: dict[str, int] = {s: 0 for s in self.shakers}
        for a in task.init:  # a problem may start with full or dirty glasses
            if a[0] == "contains":
                self.contents[a[1][0]].append(a[1][1])
            elif a[0] == "used":
                self.used[a[1][0]].add(a[1][1])
        self.clean = {c: ("clean", (c,)) in task.init for c in self.containers}
        for c in self.containers:
            self._paint(c)
        world.camera = Camera.orbit(
            world.pb, (0.5, 0.0, 0.25), 1.4, -90.0, -32.0, world.render.size
        )
        world.labels = self.labels

    @staticmethod
    def _levels(static: frozenset[Atom]) -> list[str]:
        nxt = {a[1][0]: a[1][1] for a in static if a[0] == "next"}
        start = [lv for lv in nxt if lv not in nxt.values()]
        chain = start[:1]
        while chain and chain[-1] in nxt:
            chain.append(nxt[chain[-1]])
        return chain

    # -- helpers -------------------------------------------------------------------------
    def _paint(self, c: str) -> None:
        if self.contents[c]:
            tints = [self.tint.get(b, (0.5, 0.5, 0.5)) for b in self.contents[c]]
            self.b.colour(c, np.mean(np.asarray(tints), axis=0).tolist())
        else:
            self.b.colour(c, CLEAN if self.clean[c] else DIRTY)

    def _hand_of(self, c: str) -> str:
        for h, held in self.held.items():
            if held == c:
                return h
        raise ExecutionFailure(f"{c} is not held")

    def _carry(self, h: str, to: Sequence[float], seconds: float = 0.6, tilt: float = 0.0) -> None:
        moves: dict[str, tuple[Sequence[float], Sequence[float]]] = {
            h: (tuple(self.b.pos(h)), tuple(to))
        }
        tilts: dict[str, float] = {}
        if h in self.held:
            c = self.held[h]
            moves[c] = (tuple(self.b.pos(c)), (to[0], to[1], to[2] - 0.08))
            tilts[c] = tilt
        self.b.move(moves, seconds, tilts)

    # -- primitives ----------------------------------------------------------------------
    def execute(self, call: Call, following: Call | None = None) -> None:
        """Carry out one Barman primitive."""
        name, args = call
        if name == "pick":
            c, h = args
            if h in self.held:
                raise ExecutionFailure(f"hand {h} already holds {self.held[h]}")
            if c in self.held.values():
                raise ExecutionFailure(f"{c} is already held")
            x, y, z = self.b.pos(c)
            self._carry(h, (x, y, z + 0.08))
            self.held[h] = c
            self._carry(h, (x, y, HOLD_Z))
        elif name == "place":
            c = args[0]
            h = self._hand_of(c)
            x, y, z = self.home[c]
            self._carry(h, (x, y, z + 0.08))
            del self.held[h]
            self._carry(h, self.rest[h])
        elif name == "fill":
            shot, d = args
            h = self._hand_of(shot)
            self._carry(h, np.add(self.tap[d], (0.0, 0.0, 0.08)).tolist())
            self.contents[shot] = [self.gives[d]]
            self.used[shot].add(self.gives[d])
            self.clean[shot] = False
            self._paint(shot)
            self.b.move({}, 0.3)
        elif name == "pour":
            src, dst = args
            h = self._hand_of(src)
            x, y, z = self.b.pos(dst)
            self._carry(h, (x, y + 0.06, z + 0.22))
            self._carry(h, (x, y + 0.06, z + 0.22), 0.6, tilt=1.8)
            self._pour(src, dst)
            self._carry(h, (x, y + 0.06, HOLD_Z + 0.05))
        elif name == "shake":
            s = args[0]
            h = self._hand_of(s)
            x, y, z = self.b.pos(h)
            for _ in range(3):
                self._carry(h, (x, y, z + 0.08), 0.15)
                self._carry(h, (x, y, z), 0.15)
            mix = frozenset(self.contents[s])
            if mix not in self.recipes:
                raise ExecutionFailure(f"shaking {s} with {sorted(mix)} makes no cocktail")
            self.contents[s] = [self.recipes[mix]]
            self.shaked[s] = True
            self._paint(s)
        elif name in ("empty", "clean"):
            c = args[0]
            h = self._hand_of(c)
            x, y, _ = self.b.pos(h)
            self._carry(h, (x - 0.1, y, HOLD_Z), 0.3, tilt=2.5 if name == "empty" else 0.0)
            if name == "empty":
                self.contents[c] = []
                self.shaked[c] = False
                self.portions[c] = 0
            else:
                if self.contents[c]:
                    raise ExecutionFailure(f"cannot clean {c}: it is not empty")
                self.clean[c] = True
                self.used[c] = set()
            self._paint(c)
            self._carry(h, (x, y, HOLD_Z), 0.3)
        else:
            raise ExecutionFailure(f"the barman scene has no primitive {name!r}")

    def _pour(self, src: str, dst: str) -> None:
        if not self.contents[src]:
            raise ExecutionFailure(f"{src} is empty: nothing to pour")
        if dst in self.shakers:
            self.contents[dst] = self.contents[dst] + self.contents[src]
            self.contents[src] = []
        else:
            if self.contents[dst]:
                raise ExecutionFailure(f"{dst} is not empty")
            self.contents[dst] = list(self.contents[src][-1:])
            if src in self.shakers:  # one portion leaves; the shaker stays wet with the drink
                self.portions[src] = max(0, self.portions[src] - 1)
            else:
                self.contents[src] = []
        if dst in self.shakers:
            self.portions[dst] += 1
        self.clean[dst] = False
        self.used[dst].update(self.contents[dst])
        self._paint(src)
        self._paint(dst)

    # -- reading back --------------------------------------------------------------------
    def read_back(self) -> frozenset[Atom]:
        """Read where the containers are from poses and what they hold from the drink model."""
        facts: set[Atom] = set()
        for h in self.hands:
            hp = self.b.pos(h)
            at_hand = [
                c
                for c in self.containers
                if np.linalg.norm(self.b.pos(c) - hp + (0, 0, 0.08)) < 0.03
            ]
            for c in at_hand:
                facts.add(("holding", (h, c)))
            if not at_hand:
                facts.add(("handempty", (h,)))
        for c in self.containers:
            if np.linalg.norm(self.b.pos(c) - np.asarray(self.home[c])) < 0.01:
                facts.add(("ontable", (c,)))
            contents = self.contents[c]
            if c in self.shakers and self.shaked[c] and contents:
                contents = contents[:1]
            for b in sorted(set(contents)):
                facts.add(("contains", (c, b)))
            if not contents:
                facts.add(("empty", (c,)))
            if self.clean[c]:
                facts.add(("clean", (c,)))
            for b in sorted(self.used[c]):
                facts.add(("used", (c, b)))
        for s in self.shakers:
            if self.levels:
                facts.add(
                    ("shaker-level", (s, self.levels[min(self.portions[s], len(self.levels) - 1)]))
                )
            if self.shaked[s]:
                facts.add(("shaked", (s,)))
            elif self.contents[s]:
                facts.add(("unshaked", (s,)))
        return frozenset(facts | task_static(self.task))

    def describe(self, facts: frozenset[Atom]) -> str:
        """Describe where the containers are and what they hold."""
        parts = []
        for c in self.containers:
            where = "on the table" if ("ontable", (c,)) in facts else "in a hand"
            what = ", ".join(
                b for p, (cc, *rest) in sorted(facts) if p == "contains" and cc == c for b in rest
            )
            parts.append(f"{c} is {where}" + (f" holding {what}" if what else ", empty"))
        return "; ".join(parts) + "."

    def labels(self) -> list[tuple[Sequence[float], str]]:
        """Label containers, dispensers and hands."""
        names = self.containers + self.dispensers + self.hands
        return [(tuple(self.b.pos(n) + [0, 0, 0.07]), n) for n in names]

    def top_camera(self, size: tuple[int, int]) -> Camera:
        """Look down on the bar."""
        return Camera.top_down(self.world.pb, (0.5, 0.0), 1.8, size)

    def bodies(self) -> dict[int, str]:
        """Map body ids of containers, dispensers and hands to their names."""
        names = set(self.containers + self.dispensers + self.hands)
        return {i: n for n, i in self.b.ids.items() if n in names}

    def park(self) -> None:
        """Bring free hands back to rest."""
        for h in self.hands:
            if h not in self.held:
                self._carry(h, self.rest[h], 0.3)
