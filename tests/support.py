"""Helpers shared by tests (importable as ``support`` thanks to pytest's pythonpath)."""

from __future__ import annotations

import random
from collections.abc import Callable, Iterator
from pathlib import Path

from nsplan.errors import ValidatorError
from nsplan.external.val import find_val
from nsplan.model import Literal, Plan, PlanStep, Task
from nsplan.pddl import load_task

DATA = Path(__file__).parent / "data"

#: (domain folder, problem stem) of every fixture that has a known-valid plan.
FIXTURES = [
    ("blocksworld", "p01"),
    ("blocksworld", "p02"),
    ("gripper", "p01"),
    ("logistics", "p01"),
    ("lights", "p01"),
    ("briefcase", "p01"),
]


#: (domain folder, problem stem) of real IPC instances under tests/data/ipc.
IPC_CASES = [
    ("ipc/blocksworld", "probBLOCKS-4-0"),
    ("ipc/blocksworld", "probBLOCKS-5-0"),
    ("ipc/gripper", "prob01"),
    ("ipc/barman", "pfile01-001"),
]


def case_paths(domain: str, problem: str) -> tuple[Path, Path]:
    """Return the domain and problem paths of a fixture or IPC case."""
    return DATA / domain / "domain.pddl", DATA / domain / f"{problem}.pddl"


def fixture_paths(domain: str, problem: str) -> tuple[Path, Path, Path]:
    """Return the domain, problem and plan paths of a fixture."""
    folder = DATA / domain
    return folder / "domain.pddl", folder / f"{problem}.pddl", folder / f"{problem}.plan"


def fixture_task(domain: str, problem: str) -> Task:
    """Load a fixture's task."""
    d, p, _ = fixture_paths(domain, problem)
    return load_task(d, p)


def plan_variants(task: Task, rng: random.Random) -> Iterator[tuple[Plan, list[Literal] | None]]:
    """Yield seeded test plans with the goal to judge them against (None: the task's own).

    A random walk of applicable actions, judged against the task's goal (usually unmet) and
    against goal literals taken from the walk's final state (met); then the walk with one
    step deleted and with two adjacent steps swapped (often inapplicable).
    """
    gen = task.successor_generator()
    state, steps = task.init, []
    for _ in range(rng.randint(1, 25)):
        applicable = gen.applicable(state)
        if not applicable:
            break
        a = rng.choice(applicable)
        steps.append(PlanStep(a.name, a.args))
        state = a.apply(state)
    goal = [Literal(at) for at in sorted(state - task.static_facts)]

    def some_goal() -> list[Literal]:
        return rng.sample(goal, min(3, len(goal)))

    yield from walk_variants(steps, some_goal, rng)


def walk_variants(
    steps: list[PlanStep], some_goal: Callable[[], list[Literal]], rng: random.Random
) -> Iterator[tuple[Plan, list[Literal] | None]]:
    """Yield a walk against the task's goal and against ``some_goal()``, then (from two
    steps on) the walk with one step deleted and with two adjacent steps swapped."""
    yield Plan(tuple(steps)), None
    yield Plan(tuple(steps)), some_goal()
    if len(steps) >= 2:
        k = rng.randrange(len(steps))
        yield Plan(tuple(steps[:k] + steps[k + 1 :])), some_goal()
        i = rng.randrange(len(steps) - 1)
        swapped = steps[:i] + [steps[i + 1], steps[i]] + steps[i + 2 :]
        yield Plan(tuple(swapped)), some_goal()


def real_val() -> str | None:
    """Return the installed VAL's path, or None (the tests that need it are skipped)."""
    try:
        return find_val()
    except ValidatorError:
        return None
