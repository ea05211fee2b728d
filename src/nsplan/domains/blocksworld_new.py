"""Blocksworld-new: restack one to three stacks of blocks in place, using named table positions.

A problem of size ``n`` has blocks ``b1..bn`` in ``k`` stacks standing at stack positions
``t1..tk`` and six empty interim positions ``p1..p6``. The goal keeps every stack at its
position and rearranges its blocks into a new random order (a stack of one block stays as
it is). ``k`` is drawn from ``1..min(3, n - 1)``, so at least one stack has two or more
blocks and no problem is solved by its initial state.

Solvable by construction: ``witness`` moves every block onto one pile at ``p1`` and then
builds each goal stack bottom-up, digging the next block out of ``p1``/``p2`` by moving the
blocks above it onto the other pile. Two free positions are all it needs.
"""

from __future__ import annotations

import random

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.render import Atom
from nsplan.domains.texts import count_word, counted, join_names, paragraph

NAME = "blocksworld-new"
INTERIM_POSITIONS = tuple(f"p{i}" for i in range(1, 7))
MAX_STACKS = 3


def _split(order: list[str], k: int, rng: random.Random) -> list[list[str]]:
    """Cut ``order`` into ``k`` non-empty runs at random places."""
    cuts = sorted(rng.sample(range(1, len(order)), k - 1))
    bounds = [0, *cuts, len(order)]
    return [order[a:b] for a, b in zip(bounds, bounds[1:], strict=False)]


def _new_order(stack: list[str], rng: random.Random) -> list[str]:
    """Shuffle a stack into an order different from the current one (if it has two blocks)."""
    if len(stack) < 2:
        return list(stack)
    order = list(stack)
    while order == stack:
        rng.shuffle(order)
    return order


def build(n: int, rng: random.Random) -> ProblemSpec:
    """Draw the stacks and their new orders, and describe both."""
    blocks = [f"b{i}" for i in range(1, n + 1)]
    k = rng.randint(1, min(MAX_STACKS, n - 1))
    order = list(blocks)
    rng.shuffle(order)
    stacks = _split(order, k, rng)  # each bottom to top
    goals = [_new_order(s, rng) for s in stacks]
    positions = [f"t{i}" for i in range(1, k + 1)]

    objects = tuple((b, "block") for b in blocks)
    objects += tuple((t, "position") for t in positions)
    objects += tuple((p, "position") for p in INTERIM_POSITIONS)
    init: list[Atom] = [("hand-empty", ())]
    goal: list[Atom] = []
    for pos, stack, target in zip(positions, stacks, goals, strict=True):
        init.extend(_stack_atoms(pos, stack))
        init.append(("clear", (stack[-1],)))
        goal.extend(_stack_atoms(pos, target))
    init.extend(("clear-table", (p,)) for p in INTERIM_POSITIONS)
    return ProblemSpec(
        objects=objects,
        init=tuple(init),
        goal=tuple(goal),
        scene_text=_scene(blocks, positions, stacks),
        goal_text=_goal(positions, goals),
    )


def _stack_atoms(pos: str, stack: list[str]) -> list[Atom]:
    atoms: list[Atom] = [("on-table", (stack[0], pos))]
    atoms.extend(("on", (upper, lower)) for lower, upper in zip(stack, stack[1:], strict=False))
    return atoms


def _relations(pos: str, stack: list[str]) -> str:
    """Spell out a stack fact by fact: 'block b3 stands on the table at position t1, ...'."""
    parts = [f"block {stack[0]} stands on the table at position {pos}"]
    parts += [f"block {u} is on block {lo}" for lo, u in zip(stack, stack[1:], strict=False)]
    return join_names(parts)


def _scene(blocks: list[str], positions: list[str], stacks: list[list[str]]) -> str:
    k = len(positions)
    parts = [
        "A robot arm works at a table and its hand is empty",
        f"The table has {counted(k, 'stack position')}, {join_names(positions)}, and six "
        f"interim positions, {join_names(list(INTERIM_POSITIONS))}, where blocks can be put down",
        f"There are {counted(len(blocks), 'block')} on the table: {join_names(blocks)}",
    ]
    for pos, stack in zip(positions, stacks, strict=True):
        if len(stack) == 1:
            head = f"At stack position {pos} there is a single block, {stack[0]}"
        else:
            head = (
                f"At stack position {pos} there is a stack of {count_word(len(stack))} blocks, "
                f"from bottom to top {join_names(stack)}"
            )
        parts.append(f"{head}: {_relations(pos, stack)}; nothing is on block {stack[-1]}")
    parts.append(f"The interim positions {join_names(list(INTERIM_POSITIONS))} are empty")
    return paragraph(parts)


def _goal(positions: list[str], goals: list[list[str]]) -> str:
    parts = [
        "Please rearrange the blocks of each stack in place, keeping every stack at its position"
    ]
    for pos, target in zip(positions, goals, strict=True):
        if len(target) == 1:
            parts.append(f"Leave block {target[0]} where it is: {_relations(pos, target)}")
        else:
            parts.append(
                f"At position {pos}, restack the blocks so that from bottom to top they are "
                f"{join_names(target)}: {_relations(pos, target)}"
            )
    return paragraph(parts)


def witness(problem: GeneratedProblem) -> tuple[str, ...]:
    """Build a valid plan: pile everything on ``p1``, then build each goal stack bottom-up."""
    stacks = _stacks(problem.init)
    goals = _stacks(problem.goal)
    plan = _Mover()
    for pos in sorted(stacks, key=_position_key):
        stack = stacks[pos]
        while stack:
            plan.move(stack, pos, "p1")
    for pos in sorted(goals, key=_position_key):
        for i, block in enumerate(goals[pos]):
            src, other = ("p1", "p2") if block in plan.piles["p1"] else ("p2", "p1")
            while plan.piles[src][-1] != block:
                plan.move(plan.piles[src], src, other)
            plan.take(plan.piles[src], src)
            if i == 0:
                plan.steps.append(f"(put-down {block} {pos})")
            else:
                plan.steps.append(f"(stack {block} {goals[pos][i - 1]})")
    return tuple(plan.steps)


class _Mover:
    """Plan-building helper for ``witness``: tracks the two buffer piles and emits steps."""

    def __init__(self) -> None:
        self.piles: dict[str, list[str]] = {"p1": [], "p2": []}
        self.steps: list[str] = []

    def take(self, pile: list[str], pos: str) -> str:
        block = pile.pop()
        if pile:
            self.steps.append(f"(unstack {block} {pile[-1]})")
        else:
            self.steps.append(f"(pick-up {block} {pos})")
        return block

    def move(self, pile: list[str], pos: str, buffer: str) -> None:
        block = self.take(pile, pos)
        target = self.piles[buffer]
        if target:
            self.steps.append(f"(stack {block} {target[-1]})")
        else:
            self.steps.append(f"(put-down {block} {buffer})")
        target.append(block)


def _stacks(atoms: tuple[Atom, ...]) -> dict[str, list[str]]:
    """Read stacks (bottom to top, by position) back from on-table/on atoms."""
    above = {args[1]: args[0] for pred, args in atoms if pred == "on"}
    stacks: dict[str, list[str]] = {}
    for pred, args in atoms:
        if pred == "on-table":
            block, pos = args
            stack = [block]
            while stack[-1] in above:
                stack.append(above[stack[-1]])
            stacks[pos] = stack
    return stacks


def _position_key(pos: str) -> tuple[str, int]:
    return (pos[0], int(pos[1:]))


DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Blocksworld-new",
    description=(
        "One robot arm restacks n blocks (1-3 stacks) in place; the table has named stack "
        "positions plus six interim positions, so every put-down says where."
    ),
    pddl_file="blocksworld_new.pddl",
    pddl_domain_name=NAME,
    min_n=2,
    sweep_ns=tuple(range(3, 11)),
    in_paper_sweep=True,
    optimal_max_n=6,
    build=build,
    witness=witness,
)
