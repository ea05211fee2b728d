"""Gripper-new: four two-gripper robots move ``n`` balls between four rooms.

Balls and robots start in random rooms; the goal puts every ball in a random room and also
fixes the room where each robot must end. At least one ball has to change rooms (goal rooms
are redrawn until one does), so the initial state never satisfies the goal.

Solvable by construction: ``witness`` lets robot1 carry the balls one at a time with its
left gripper, then sends every robot to its goal room. All rooms are connected.
"""

from __future__ import annotations

import random

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.render import Atom
from nsplan.domains.texts import counted, join_names, paragraph

NAME = "gripper-new"
ROOMS = tuple(f"room{i}" for i in range(1, 5))
ROBOTS = tuple(f"robot{i}" for i in range(1, 5))


def grippers_of(robot: str) -> tuple[str, str]:
    """Name the two grippers of a robot: robot3 has left3 and right3."""
    number = robot.removeprefix("robot")
    return (f"left{number}", f"right{number}")


def build(n: int, rng: random.Random) -> ProblemSpec:
    """Draw initial and goal rooms of robots and balls, and describe both."""
    balls = [f"ball{i}" for i in range(1, n + 1)]
    robot_start = [rng.choice(ROOMS) for _ in ROBOTS]
    ball_start = [rng.choice(ROOMS) for _ in balls]
    ball_goal = list(ball_start)
    while ball_goal == ball_start:
        ball_goal = [rng.choice(ROOMS) for _ in balls]
    robot_goal = [rng.choice(ROOMS) for _ in ROBOTS]
    grippers = [g for r in ROBOTS for g in grippers_of(r)]

    objects = tuple((r, "robot") for r in ROBOTS)
    objects += tuple((g, "gripper") for g in grippers)
    objects += tuple((x, "room") for x in ROOMS)
    objects += tuple((b, "ball") for b in balls)
    init: list[Atom] = []
    for robot, room in zip(ROBOTS, robot_start, strict=True):
        init.append(("at-robot", (robot, room)))
        init.extend(("has-gripper", (robot, g)) for g in grippers_of(robot))
    init.extend(("free", (g,)) for g in grippers)
    init.extend(("at", (b, x)) for b, x in zip(balls, ball_start, strict=True))
    goal: list[Atom] = [("at", (b, x)) for b, x in zip(balls, ball_goal, strict=True)]
    goal += [("at-robot", (r, x)) for r, x in zip(ROBOTS, robot_goal, strict=True)]
    return ProblemSpec(
        objects=objects,
        init=tuple(init),
        goal=tuple(goal),
        scene_text=_scene(balls, robot_start, ball_start, grippers),
        goal_text=_goal(balls, ball_start, ball_goal, robot_goal),
    )


def _scene(
    balls: list[str], robot_rooms: list[str], ball_rooms: list[str], grippers: list[str]
) -> str:
    has = [f"{r} has grippers {join_names(grippers_of(r))}" for r in ROBOTS]
    where_robots = [f"{r} is in {x}" for r, x in zip(ROBOTS, robot_rooms, strict=True)]
    where_balls = [f"{b} is in {x}" for b, x in zip(balls, ball_rooms, strict=True)]
    return paragraph(
        [
            f"There are four rooms, {join_names(ROOMS)}, and any robot can move between them",
            f"Four robots work there, {join_names(ROBOTS)}, each with two grippers: "
            f"{join_names(has)}",
            f"The grippers are free: {join_names(grippers)}",
            f"As for the robots, {join_names(where_robots)}",
            f"There are {counted(len(balls), 'ball')}, {join_names(balls)}: "
            f"{join_names(where_balls)}",
        ]
    )


def _goal(balls: list[str], start: list[str], goal: list[str], robot_goal: list[str]) -> str:
    trips = zip(balls, start, goal, strict=True)
    moves = [f"{b} to {g}" for b, s, g in trips if s != g]
    keeps = [f"{b} in {g}" for b, s, g in zip(balls, start, goal, strict=True) if s == g]
    ends = [f"{r} in {x}" for r, x in zip(ROBOTS, robot_goal, strict=True)]
    parts = [f"Please move {join_names(moves)}"]
    if keeps:
        parts.append(f"Keep {join_names(keeps)}")
    parts.append(f"When you are done, park {join_names(ends)}")
    return paragraph(parts)


def witness(problem: GeneratedProblem) -> tuple[str, ...]:
    """Build a valid plan: robot1 ferries each misplaced ball, then every robot parks."""
    robot_at = {args[0]: args[1] for pred, args in problem.init if pred == "at-robot"}
    ball_at = {args[0]: args[1] for pred, args in problem.init if pred == "at"}
    steps: list[str] = []

    def go(robot: str, room: str) -> None:
        if robot_at[robot] != room:
            steps.append(f"(move {robot} {robot_at[robot]} {room})")
            robot_at[robot] = room

    carrier = ROBOTS[0]
    hand = grippers_of(carrier)[0]
    for pred, (obj, room) in problem.goal:
        if pred == "at" and ball_at[obj] != room:
            go(carrier, ball_at[obj])
            steps.append(f"(pick {carrier} {obj} {ball_at[obj]} {hand})")
            go(carrier, room)
            steps.append(f"(drop {carrier} {obj} {room} {hand})")
    for pred, (obj, room) in problem.goal:
        if pred == "at-robot":
            go(obj, room)
    return tuple(steps)


DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Gripper-new",
    description=(
        "Four robots with two grippers each move n balls among four rooms; initial and goal "
        "rooms of balls and robots are random."
    ),
    pddl_file="gripper_new.pddl",
    pddl_domain_name=NAME,
    min_n=1,
    sweep_ns=tuple(range(2, 11)),
    in_paper_sweep=True,
    optimal_max_n=6,
    build=build,
    witness=witness,
)
