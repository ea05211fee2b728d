"""``PlanValidator(name="nsplan-validator")`` against UP's own ``SequentialPlanValidator``.

A differential test: seeded mutations of valid plans (a step dropped, two swapped, the plan
cut short) must get the same verdict, the same reason and the same failing step from both.
"""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
from unified_planning.engines import (
    FailedValidationReason,
    SequentialPlanValidator,
    ValidationResultStatus,
)
from unified_planning.io import PDDLReader
from unified_planning.plans import SequentialPlan, TimeTriggeredPlan
from unified_planning.shortcuts import OneshotPlanner, PlanValidator

import nsplan.up  # noqa: F401 - registers the engines
from nsplan.domains import get_domain


def _solved(domain: str, n: int, index: int) -> tuple[object, list[object]]:
    """Return a generated problem read by UP and a valid plan of it, as a list of steps."""
    dom = get_domain(domain)
    generated = dom.generate(n=n, seed=0, index=index)
    problem = PDDLReader().parse_problem_string(dom.domain_pddl, generated.problem_pddl)
    with OneshotPlanner(name="nsplan") as planner:
        result = planner.solve(problem, timeout=60)
    return problem, list(result.plan.actions)


def _mutations(steps: list[object], rng: random.Random) -> list[list[object]]:
    """Return the plan itself and seeded broken variants of it."""
    out = [steps, steps[:-1], steps[1:]]
    for _ in range(4):
        i, j = sorted(rng.sample(range(len(steps)), 2))
        swapped = list(steps)
        swapped[i], swapped[j] = swapped[j], swapped[i]
        out.append(swapped)
        out.append(steps[:i] + steps[i + 1 :])
    return out


@pytest.mark.parametrize(
    ("domain", "n"), [("blocksworld-new", 4), ("gripper-new", 3), ("barman-new", 2)]
)
def test_verdicts_agree_with_ups_validator(domain: str, n: int) -> None:
    """Valid or not, why, and which step: nsplan's validator says what UP's says."""
    problem, steps = _solved(domain, n, index=1)
    rng = random.Random(23)
    reference = SequentialPlanValidator()
    verdicts = []
    with PlanValidator(name="nsplan-validator") as validator:
        for variant in _mutations(steps, rng):
            plan = SequentialPlan(variant)
            ours, theirs = validator.validate(problem, plan), reference.validate(problem, plan)
            assert ours.status is theirs.status, (variant, theirs.log_messages)
            assert ours.reason is theirs.reason
            assert ours.inapplicable_action is theirs.inapplicable_action
            verdicts.append(ours.status)
    assert ValidationResultStatus.VALID in verdicts
    assert ValidationResultStatus.INVALID in verdicts


def test_invalid_plan_names_the_step_and_nsplans_reason() -> None:
    """The first step that cannot run is UP's ``inapplicable_action``; nsplan says why."""
    problem, steps = _solved("blocksworld-new", 3, index=0)
    broken = SequentialPlan(steps[1:])
    with PlanValidator(name="nsplan-validator") as validator:
        verdict = validator.validate(problem, broken)
    assert verdict.status is ValidationResultStatus.INVALID
    assert verdict.reason is FailedValidationReason.INAPPLICABLE_ACTION
    assert verdict.inapplicable_action is steps[1]
    (message,) = verdict.log_messages
    assert message.message.startswith("plan invalid: step 1 ")


def test_short_plan_is_unmet_goals() -> None:
    """Every step applies but the goal is not reached: UNSATISFIED_GOALS, no action named."""
    problem, steps = _solved("gripper-new", 2, index=0)
    with PlanValidator(name="nsplan-validator") as validator:
        verdict = validator.validate(problem, SequentialPlan(steps[:-1]))
    assert verdict.status is ValidationResultStatus.INVALID
    assert verdict.reason is FailedValidationReason.UNSATISFIED_GOALS
    assert verdict.inapplicable_action is None


def test_time_triggered_plan_is_not_judged() -> None:
    """A plan that is not sequential: UP warns, and nsplan cannot tell (UNKNOWN)."""
    problem, steps = _solved("blocksworld-new", 2, index=0)
    timed = TimeTriggeredPlan([(Fraction(i), step, None) for i, step in enumerate(steps)])
    with PlanValidator(name="nsplan-validator") as validator:
        with pytest.warns(UserWarning, match="cannot validate this kind of plan"):
            verdict = validator.validate(problem, timed)
    assert verdict.status is ValidationResultStatus.UNKNOWN
    assert "sequential plans" in verdict.log_messages[0].message


def test_validator_takes_no_parameters() -> None:
    """A parameter meant for the planner is refused by the validator, not ignored."""
    from nsplan.errors import ConfigError

    with pytest.raises(ConfigError, match="takes no parameters"):
        PlanValidator(name="nsplan-validator", params={"method": "fd"})
