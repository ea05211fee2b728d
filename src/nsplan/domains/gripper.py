"""Classic gripper (IPC-1998, untyped STRIPS): one robot, two grippers, two rooms.

The domain text is the IPC-1998 file verbatim. Each IPC problem has all balls in ``rooma``
and asks for all of them in ``roomb``, which leaves nothing to draw at random; the generator
keeps the IPC objects and predicates but draws each ball's initial and goal room and
Robby's start room (at least one ball must change rooms), so that different seeds give
different problems.

Solvable by construction: ``witness`` carries the misplaced balls one at a time.
"""

from __future__ import annotations

import random

from nsplan.domains.base import UNTYPED, BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.render import Atom
from nsplan.domains.texts import counted, join_names, paragraph

NAME = "gripper"
ROOMS = ("rooma", "roomb")
GRIPPERS = ("left", "right")


def build(n: int, rng: random.Random) -> ProblemSpec:
    """Draw Robby's room and the balls' initial and goal rooms, and describe them."""
    balls = [f"ball{i}" for i in range(1, n + 1)]
    robby = rng.choice(ROOMS)
    start = [rng.choice(ROOMS) for _ in balls]
    target = list(start)
    while target == start:
        target = [rng.choice(ROOMS) for _ in balls]
    objects = tuple((x, UNTYPED) for x in (*ROOMS, *balls, *GRIPPERS))
    init: list[Atom] = [("room", (x,)) for x in ROOMS]
    init += [("ball", (b,)) for b in balls]
    init += [("at-robby", (robby,))]
    init += [("free", (g,)) for g in GRIPPERS]
    init += [("at", (b, x)) for b, x in zip(balls, start, strict=True)]
    init += [("gripper", (g,)) for g in GRIPPERS]
    goal = tuple(("at", (b, x)) for b, x in zip(balls, target, strict=True))
    where = [f"{b} is in {x}" for b, x in zip(balls, start, strict=True)]
    moves = [f"{b} to {g}" for b, s, g in zip(balls, start, target, strict=True) if s != g]
    keeps = [f"{b} in {g}" for b, s, g in zip(balls, start, target, strict=True) if s == g]
    scene = paragraph(
        [
            f"There are two rooms, {join_names(ROOMS)}, and the robot Robby can move between them",
            f"Robby is in room {robby}",
            f"Robby has two grippers, {join_names(GRIPPERS)}, and both grippers are free",
            f"There are {counted(n, 'ball')}, {join_names(balls)}: {join_names(where)}",
        ]
    )
    return ProblemSpec(
        objects=objects,
        init=tuple(init),
        goal=goal,
        scene_text=scene,
        goal_text=paragraph(
            [f"Please move {join_names(moves)}", f"Keep {join_names(keeps)}" if keeps else ""]
        ),
    )


def witness(problem: GeneratedProblem) -> tuple[str, ...]:
    """Build a valid plan: Robby ferries each misplaced ball with its left gripper."""
    robby = next(args[0] for pred, args in problem.init if pred == "at-robby")
    ball_at = {args[0]: args[1] for pred, args in problem.init if pred == "at"}
    steps: list[str] = []
    for _, (ball, room) in problem.goal:
        if ball_at[ball] == room:
            continue
        if robby != ball_at[ball]:
            steps.append(f"(move {robby} {ball_at[ball]})")
            robby = ball_at[ball]
        steps += [
            f"(pick {ball} {robby} left)",
            f"(move {robby} {room})",
            f"(drop {ball} {room} left)",
        ]
        robby = room
    return tuple(steps)


DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Gripper (IPC-1998)",
    description="The classic gripper: one robot with two grippers moves n balls between two rooms.",
    pddl_file="gripper.pddl",
    pddl_domain_name="gripper-strips",
    min_n=1,
    sweep_ns=tuple(range(2, 11)),
    in_paper_sweep=False,
    optimal_max_n=10,
    build=build,
    witness=witness,
)
