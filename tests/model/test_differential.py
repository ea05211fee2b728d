"""Differential test: nsplan's validator and unified-planning's agree on seeded random plans.

unified-planning (its PDDL reader and SequentialPlanValidator) is an independent
implementation of the same semantics. Plans are random walks of applicable actions, judged
against the fixture's goal and against a goal taken from the walk's own final state, plus the
same walks with one step deleted or two steps swapped, so both verdicts occur often.
"""

from __future__ import annotations

import random
import zlib

import pytest

from nsplan.model import Plan, format_plan, validate
from support import FIXTURES, fixture_paths, fixture_task, plan_variants

up = pytest.importorskip("unified_planning", reason="unified-planning is a test dependency")
from unified_planning.engines import SequentialPlanValidator, ValidationResultStatus  # noqa: E402
from unified_planning.io import PDDLReader  # noqa: E402
from unified_planning.shortcuts import get_environment  # noqa: E402

get_environment().credits_stream = None


def _up_verdict(domain_text: str, problem_text: str, plan: Plan, parsed: dict[str, object]) -> bool:
    reader = PDDLReader()
    if problem_text not in parsed:  # UP's reader is slow: parse each problem text once
        parsed[problem_text] = reader.parse_problem_string(domain_text, problem_text)
    problem = parsed[problem_text]
    up_plan = reader.parse_plan_string(problem, format_plan(plan))
    result = SequentialPlanValidator().validate(problem, up_plan)
    return bool(result.status == ValidationResultStatus.VALID)


@pytest.mark.parametrize("fixture_id", FIXTURES, ids=[f"{d}-{p}" for d, p in FIXTURES])
def test_verdicts_agree_with_unified_planning(fixture_id: tuple[str, str]) -> None:
    """On ~32 seeded plans per fixture, both validators give the same verdict."""
    task = fixture_task(*fixture_id)
    domain_text = fixture_paths(*fixture_id)[0].read_text()
    rng = random.Random(zlib.crc32("-".join(fixture_id).encode()))
    verdicts = []
    parsed: dict[str, object] = {}
    for _ in range(8):
        for plan, goal in plan_variants(task, rng):
            judged = task if goal is None else task.with_problem(goal=goal)
            ours = validate(judged, plan).valid
            theirs = _up_verdict(domain_text, judged.problem_pddl(), plan, parsed)
            assert ours == theirs, f"disagree on {format_plan(plan)} goal={goal}"
            verdicts.append(ours)
    assert True in verdicts and False in verdicts  # both outcomes were exercised
