"""The validator: valid plans pass; broken plans fail at the right step for the right reason."""

from __future__ import annotations

import pytest

from nsplan.model import FailureKind, Plan, PlanStep, read_plan, validate
from support import fixture_paths, fixture_task


def test_known_valid_plans_validate(fixture: tuple[str, str]) -> None:
    """Every fixture's reference plan is valid and reaches the goal."""
    task = fixture_task(*fixture)
    plan = read_plan(fixture_paths(*fixture)[2])
    report = validate(task, plan)
    assert report.valid, report.describe()
    assert report.steps_applied == len(plan) and report.cost == len(plan)
    assert task.is_goal(report.final_state)


def _first_failure(task, plan):  # type: ignore[no-untyped-def]
    report = validate(task, plan)
    assert not report.valid
    return report


def test_deleted_step_fails_at_the_next_step(fixture: tuple[str, str]) -> None:
    """Deleting a step makes the plan invalid, at or after the deleted position."""
    task = fixture_task(*fixture)
    plan = read_plan(fixture_paths(*fixture)[2])
    for k in range(len(plan)):
        broken = Plan(plan.steps[:k] + plan.steps[k + 1 :])
        report = validate(task, broken)
        if report.valid:  # some steps are redundant in some plans; the rest must fail
            continue
        if report.failure is not None:
            assert report.failure.index >= k
            assert report.failure.kind is FailureKind.PRECONDITION
            assert report.failure.false_preconditions
        else:
            assert report.unmet_goals


def test_swapped_steps_report_the_exact_step_and_preconditions() -> None:
    """Swapping the first two steps of blocksworld p01 fails at step 0 with (holding c) false."""
    task = fixture_task("blocksworld", "p01")
    plan = read_plan(fixture_paths("blocksworld", "p01")[2])
    assert plan.steps[0] == PlanStep("unstack", ("c", "a"))
    swapped = Plan((plan.steps[1], plan.steps[0], *plan.steps[2:]))
    report = _first_failure(task, swapped)
    assert report.failure is not None
    assert report.failure.index == 0
    assert report.failure.step == PlanStep("stack", ("c", "d"))
    assert report.failure.false_preconditions == ("(holding c)",)
    assert "step 1 (stack c d): false preconditions (holding c)" in report.describe()


def test_wrong_object_is_a_bad_step() -> None:
    """A step naming an unknown object is reported as such, with its index."""
    task = fixture_task("blocksworld", "p01")
    plan = read_plan(fixture_paths("blocksworld", "p01")[2])
    bad = Plan(plan.steps[:3] + (PlanStep("pick-up", ("zz",)),) + plan.steps[4:])
    report = _first_failure(task, bad)
    assert report.failure is not None and report.failure.index == 3
    assert report.failure.kind is FailureKind.BAD_STEP
    assert "unknown object 'zz'" in report.failure.message


@pytest.mark.parametrize(
    ("step", "kind", "message"),
    [
        (PlanStep("fly", ("a",)), FailureKind.UNKNOWN_ACTION, "unknown action 'fly'"),
        (PlanStep("unstack", ("c",)), FailureKind.BAD_STEP, "takes 2 argument(s), got 1"),
        (PlanStep("pick-up", ("a", "b")), FailureKind.BAD_STEP, "takes 1 argument(s), got 2"),
    ],
)
def test_unknown_action_and_wrong_arity(step: PlanStep, kind: FailureKind, message: str) -> None:
    """Unknown action names and wrong arities are reported, never raised."""
    report = _first_failure(fixture_task("blocksworld", "p01"), Plan((step,)))
    assert report.failure is not None and report.failure.kind is kind
    assert message in report.failure.message


def test_wrong_type_is_a_bad_step() -> None:
    """A typed parameter given an object of another type is a bad step."""
    task = fixture_task("logistics", "p01")
    report = _first_failure(
        task, Plan((PlanStep("drive-truck", ("plane1", "apt1", "pos1", "city1")),))
    )
    assert report.failure is not None and report.failure.kind is FailureKind.BAD_STEP
    assert "does not fit parameter ?truck - truck" in report.failure.message


def test_all_steps_apply_but_goal_unmet() -> None:
    """A plan that stops early lists exactly the unmet goal literals."""
    task = fixture_task("blocksworld", "p01")
    plan = read_plan(fixture_paths("blocksworld", "p01")[2])
    report = validate(task, Plan(plan.steps[:-2]))
    assert report.failure is None and report.kind is FailureKind.GOAL
    assert [str(g) for g in report.unmet_goals] == ["(on d c)"]


def test_negative_goal_and_precondition() -> None:
    """Negative preconditions block a step; a negative goal literal is checked."""
    task = fixture_task("lights", "p01")
    report = _first_failure(task, Plan((PlanStep("switch-on", ("hall",)),)))
    assert report.failure is not None
    assert report.failure.false_preconditions == ("(not (lit hall))",)
    plan = read_plan(fixture_paths("lights", "p01")[2])
    without_off = Plan(plan.steps[1:])
    report = validate(task, without_off)
    assert [str(g) for g in report.unmet_goals] == ["(not (lit hall))"]


def test_equality_constraint_rejects_step() -> None:
    """(not (= ?from ?to)) makes walking from a room to itself a bad step."""
    report = _first_failure(
        fixture_task("lights", "p01"), Plan((PlanStep("walk", ("hall", "hall")),))
    )
    assert report.failure is not None and report.failure.kind is FailureKind.BAD_STEP


def test_conditional_effects_move_contents() -> None:
    """Moving the briefcase moves what is in it and nothing else."""
    task = fixture_task("briefcase", "p01")
    plan = Plan.of(["(put-in dictionary home)", "(move home office)"])
    state = validate(task, plan).final_state
    assert ("at", ("dictionary", "office")) in state
    assert ("at", ("dictionary", "home")) not in state
    assert ("at", ("paycheck", "home")) in state


def test_json_verdict_shape() -> None:
    """The JSON verdict carries the 0-based index, 1-based step, action and preconditions."""
    task = fixture_task("blocksworld", "p01")
    data = validate(task, Plan((PlanStep("put-down", ("c",)),))).to_record()
    assert data["valid"] is False
    assert data["failure"]["index"] == 0 and data["failure"]["step"] == 1
    assert data["failure"]["action"] == "(put-down c)"
    assert data["failure"]["false_preconditions"] == ["(holding c)"]
