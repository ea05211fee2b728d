"""nsplan's validator against the real VAL on domains with derived predicates.

Seeded random walks over the derived fixtures (and the walks with a step deleted or two
steps swapped, which often break a derived precondition), judged against the task's goal
and against goals of derived atoms taken from the walk's end: the verdicts must agree, and
the costs of valid plans too.
"""

from __future__ import annotations

import random
import re
import zlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from nsplan.external.val import run_val
from nsplan.model import Literal, Plan, PlanStep, Task, format_plan, validate
from nsplan.model.plan import read_plan
from nsplan.pddl import load_task
from support import DATA, real_val, walk_variants

DERIVED = DATA / "derived"
CASES = ["blocksworld", "rooms"]


REAL_VAL = real_val()
pytestmark = pytest.mark.skipif(REAL_VAL is None, reason="VAL (Validate) is not installed")


def _walks(task: Task, rng: random.Random) -> Iterator[tuple[Plan, list[Literal] | None]]:
    """Yield a random walk (applicability judged on derived states) and broken variants."""
    gen = task.successor_generator()
    state, steps = task.init, []
    for _ in range(rng.randint(1, 12)):
        options = gen.applicable(task.derive(state))
        if not options:
            break
        action = rng.choice(options)
        steps.append(PlanStep(action.name, action.args))
        state = task.basic(action.apply(task.derive(state)))
    derived = sorted(a for a in task.derive(state) if a[0] in task.domain.derived_predicates)
    negated = sorted(
        a
        for a in task.derive(task.init) - task.derive(state)
        if a[0] in task.domain.derived_predicates
    )

    def some_goal() -> list[Literal]:
        goal = [Literal(a) for a in rng.sample(derived, min(2, len(derived)))]
        if negated:
            goal.append(Literal(rng.choice(negated), False))
        return goal

    yield from walk_variants(steps, some_goal, rng)


def _val_cost(output: str) -> int:
    found = re.search(r"Final value: (\d+)", output)
    assert found is not None, output
    return int(found.group(1))


def _paths(folder: str) -> tuple[Path, Path]:
    return DERIVED / folder / "domain.pddl", DERIVED / folder / "p01.pddl"


@pytest.mark.parametrize("folder", CASES)
def test_same_verdict_and_cost_as_val(folder: str) -> None:
    """On seeded walks and broken walks, nsplan and VAL agree on verdict and cost."""
    assert REAL_VAL is not None
    domain_path, problem_path = _paths(folder)
    task = load_task(domain_path, problem_path)
    domain_text = domain_path.read_text()
    rng = random.Random(zlib.crc32(folder.encode()))
    verdicts = []
    for _ in range(6):
        for plan, goal in _walks(task, rng):
            judged = task if goal is None else task.with_problem(goal=goal)
            problem_text = problem_path.read_text() if goal is None else judged.problem_pddl()
            ours = validate(judged, plan)
            theirs = run_val(REAL_VAL, domain_text, problem_text, format_plan(plan))
            assert ours.valid == theirs.valid, (format_plan(plan), theirs.output_tail)
            if ours.valid:
                assert ours.cost == _val_cost(theirs.output_tail)
            verdicts.append((ours.valid, ours.kind))
    assert any(v for v, _ in verdicts) and any(not v for v, _ in verdicts)


@pytest.mark.parametrize("folder", CASES)
def test_val_agrees_on_the_reference_plan_and_its_broken_forms(folder: str) -> None:
    """The fixture's plan is valid for both; without its last step, or its first, it is
    invalid for both (a derived precondition or a derived goal fails)."""
    assert REAL_VAL is not None
    domain_path, problem_path = _paths(folder)
    task = load_task(domain_path, problem_path)
    plan = read_plan(DERIVED / folder / "p01.plan")
    texts = (domain_path.read_text(), problem_path.read_text())
    for variant, expected in [
        (plan, True),
        (Plan(plan.steps[:-1]), False),
        (Plan(plan.steps[1:]), False),
    ]:
        ours = validate(task, variant)
        theirs = run_val(REAL_VAL, *texts, format_plan(variant))
        assert ours.valid is theirs.valid is expected, theirs.output_tail
        if expected:
            assert ours.cost == _val_cost(theirs.output_tail) == len(plan)
