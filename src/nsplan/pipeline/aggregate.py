"""Aggregation: join the sub-plans, drop steps the joined plan does not need, validate it.

Sub-plans are found one subgoal at a time, so the joined plan can hold detours that only a
later subgoal makes pointless (a block put down at one place and later moved again). Greedy
action elimination (Nakhost and Mueller 2010) removes a step together with the steps that
depend on it whenever what is left still reaches the goal; it never makes a plan longer and
is checked by simulation, so it cannot make an invalid plan look valid. The verdict is
nsplan's validator on the whole original problem, and VAL's too when a binary is given.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from nsplan.errors import GroundingError, ValidatorError
from nsplan.model import Plan, PlanStep, format_plan, validate

if TYPE_CHECKING:
    from nsplan.model import Task

__all__ = ["eliminate_actions", "join_plans", "validate_plan"]


def join_plans(plans: Sequence[Plan]) -> Plan:
    """Concatenate sub-plans in order."""
    steps: list[PlanStep] = []
    for plan in plans:
        steps.extend(plan.steps)
    return Plan(tuple(steps))


def eliminate_actions(
    task: Task,
    plan: Plan,
    max_length: int = 400,
    should_stop: Callable[[], bool] | None = None,
) -> Plan:
    """Return ``plan`` with greedily eliminable steps removed (never longer, still valid).

    For each step in turn, drop it and every later step that becomes inapplicable; keep the
    shorter plan if it still reaches the goal. Plans over ``max_length`` steps are returned
    as they are (the check is quadratic). An invalid input plan is returned unchanged.
    ``should_stop`` is asked before each step is tried: when it says so, the plan shortened
    so far is returned (every accepted removal keeps it valid), so a caller with a deadline
    is not held up by a long plan's quadratic pass.
    """
    if len(plan) > max_length or not validate(task, plan).valid:
        return plan
    try:
        actions = [task.ground(s.name, s.args) for s in plan.steps]
    except GroundingError:
        return plan
    i = 0
    while i < len(actions):
        if should_stop is not None and should_stop():
            break
        state = task.init
        for a in actions[:i]:
            state = a.apply_unchecked(state)
        kept: list[int] = []
        for j in range(i + 1, len(actions)):
            if actions[j].applicable(state):
                state = actions[j].apply_unchecked(state)
                kept.append(j)
        if task.is_goal(state):
            actions = actions[:i] + [actions[j] for j in kept]
            # Stay at i: the step now at i is new and may be removable too.
        else:
            i += 1
    return Plan(tuple(PlanStep(a.name, a.args) for a in actions))


def validate_plan(task: Task, plan: Plan, val_binary: str | None = None) -> dict[str, Any]:
    """Judge ``plan`` on ``task``: nsplan's validator, and VAL's when ``val_binary`` is given.

    The plan is valid only if every validator run accepts it. A VAL that cannot be run is an
    invalid verdict with the reason, never a silent pass.
    """
    report = validate(task, plan)
    out: dict[str, Any] = {"valid": report.valid, "nsplan": report.to_record(), "val": None}
    if val_binary is not None:
        from nsplan.external.val import run_val

        try:
            verdict = run_val(val_binary, task.domain_pddl, task.problem_pddl(), format_plan(plan))
        except ValidatorError as exc:
            out["val"] = {"valid": False, "error": str(exc)}
            out["valid"] = False
        else:
            out["val"] = {"valid": verdict.valid, "returncode": verdict.returncode}
            out["valid"] = out["valid"] and verdict.valid
    out["describe"] = report.describe()
    return out
