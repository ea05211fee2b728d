"""Classic blocksworld (IPC-2000, 4 operators, typed): random towers to random towers.

The domain text is the IPC-2000 track-1 typed file verbatim, so the real IPC problems
(``probBLOCKS-*``) run against it unchanged. Problems of size ``n`` put blocks ``b1..bn``
into random towers (a uniformly random order cut at random places) and ask for a different
random set of towers; the goal names every ``on`` relation and every block on the table.

Solvable by construction: ``witness`` puts every block on the table, then builds the goal
towers bottom-up; the table is unbounded in this domain.
"""

from __future__ import annotations

import random

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.render import Atom
from nsplan.domains.texts import count_word, counted, join_names, paragraph

NAME = "blocksworld"


def _towers(blocks: list[str], rng: random.Random) -> list[list[str]]:
    order = list(blocks)
    rng.shuffle(order)
    k = rng.randint(1, len(order))
    cuts = sorted(rng.sample(range(1, len(order)), k - 1))
    bounds = [0, *cuts, len(order)]
    return [order[a:b] for a, b in zip(bounds, bounds[1:], strict=False)]


def _canonical(towers: list[list[str]]) -> list[list[str]]:
    return sorted(towers)


def build(n: int, rng: random.Random) -> ProblemSpec:
    """Draw initial and goal towers (different as sets of towers), and describe both."""
    blocks = [f"b{i}" for i in range(1, n + 1)]
    start = _towers(blocks, rng)
    target = _towers(blocks, rng)
    while _canonical(target) == _canonical(start):
        target = _towers(blocks, rng)
    init: list[Atom] = [("clear", (t[-1],)) for t in start]
    init += [("ontable", (t[0],)) for t in start]
    init += [a for t in start for a in _ons(t)]
    init.append(("handempty", ()))
    goal: list[Atom] = [a for t in target for a in _ons(t)]
    goal += [("ontable", (t[0],)) for t in target]
    return ProblemSpec(
        objects=tuple((b, "block") for b in blocks),
        init=tuple(init),
        goal=tuple(goal),
        scene_text=_scene(blocks, start),
        goal_text=_goal(target),
    )


def _ons(tower: list[str]) -> list[Atom]:
    return [("on", (upper, lower)) for lower, upper in zip(tower, tower[1:], strict=False)]


def _relations(tower: list[str]) -> str:
    parts = [f"block {tower[0]} is on the table"]
    parts += [f"block {u} is on block {lo}" for lo, u in zip(tower, tower[1:], strict=False)]
    return join_names(parts)


def _scene(blocks: list[str], towers: list[list[str]]) -> str:
    parts = [
        "A robot hand works at a table and the hand is empty",
        f"There are {counted(len(blocks), 'block')}: {join_names(blocks)}",
    ]
    for tower in towers:
        if len(tower) == 1:
            head = f"One block stands alone, {tower[0]}"
        else:
            head = (
                f"There is a tower of {count_word(len(tower))} blocks, from bottom to top "
                f"{join_names(tower)}"
            )
        parts.append(f"{head}: {_relations(tower)}; nothing is on block {tower[-1]}")
    return paragraph(parts)


def _goal(towers: list[list[str]]) -> str:
    parts = [f"Please rebuild the blocks into {counted(len(towers), 'tower')}"]
    for tower in towers:
        if len(tower) == 1:
            parts.append(f"Leave a block alone on the table: {_relations(tower)}")
        else:
            parts.append(f"Build, from bottom to top, {join_names(tower)}: {_relations(tower)}")
    return paragraph(parts)


def witness(problem: GeneratedProblem) -> tuple[str, ...]:
    """Build a valid plan: unstack every tower onto the table, then stack the goal towers."""
    steps: list[str] = []
    below = {args[0]: args[1] for pred, args in problem.init if pred == "on"}
    for pred, args in problem.init:
        if pred == "clear":
            top = args[0]
            while top in below:
                steps += [f"(unstack {top} {below[top]})", f"(put-down {top})"]
                top = below[top]
    above = {args[1]: args[0] for pred, args in problem.goal if pred == "on"}
    for pred, args in problem.goal:
        if pred == "ontable":
            lower = args[0]
            while lower in above:
                steps += [f"(pick-up {above[lower]})", f"(stack {above[lower]} {lower})"]
                lower = above[lower]
    return tuple(steps)


DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Blocksworld (IPC-2000)",
    description="The classic 4-operator blocksworld: n blocks from random towers to random towers.",
    pddl_file="blocksworld.pddl",
    pddl_domain_name="BLOCKS",
    min_n=2,
    sweep_ns=tuple(range(3, 11)),
    in_paper_sweep=False,
    optimal_max_n=10,
    build=build,
    witness=witness,
    variant_files=("blocksworld_untyped.pddl",),
)
