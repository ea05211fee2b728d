"""Validate a plan by simulation: the verdict, or exactly why and where the plan fails."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

from nsplan.errors import GroundingError
from nsplan.model.atoms import Literal, State
from nsplan.model.plan import Plan, PlanStep
from nsplan.model.task import Task


class FailureKind(Enum):
    """Why a plan is invalid."""

    PRECONDITION = "precondition"  # a step's preconditions are false
    UNKNOWN_ACTION = "unknown-action"  # a step names an action the domain does not have
    BAD_STEP = "bad-step"  # wrong arity, unknown object, wrong type, violated (in)equality
    GOAL = "goal"  # every step applies but the goal is not reached


@dataclass(frozen=True, slots=True)
class StepFailure:
    """The first step that cannot be executed; ``index`` is 0-based."""

    index: int
    step: PlanStep
    kind: FailureKind
    message: str
    false_preconditions: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class ValidationReport:
    """The verdict on a plan; ``final_state`` is the state after the last applied step."""

    valid: bool
    steps_applied: int
    cost: int
    failure: StepFailure | None
    unmet_goals: tuple[Literal, ...]
    final_state: State
    goal_condition_false: bool = False  # the non-literal part of the goal (or, forall) is false

    @property
    def kind(self) -> FailureKind | None:
        """Return why the plan failed, or None if it is valid."""
        if self.failure is not None:
            return self.failure.kind
        return FailureKind.GOAL if self.unmet_goals or self.goal_condition_false else None

    def describe(self) -> str:
        """Say in one or two lines what the verdict is, for people."""
        if self.valid:
            return f"plan valid: {self.steps_applied} steps, cost {self.cost}"
        if self.failure is not None:
            f = self.failure
            text = f"plan invalid: step {f.index + 1} {f.step}: {f.message}"
            return text
        unmet = [str(g) for g in self.unmet_goals]
        if self.goal_condition_false:
            unmet.append("the goal's condition")
        return "plan invalid: every step applies but goal literals are unmet: " + ", ".join(unmet)

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-ready dict (steps are 1-based in ``step`` and 0-based in ``index``)."""
        out: dict[str, Any] = {
            "valid": self.valid,
            "steps_applied": self.steps_applied,
            "cost": self.cost,
            "failure": None,
            "unmet_goals": [str(g) for g in self.unmet_goals],
        }
        if self.failure is not None:
            f = self.failure
            out["failure"] = {
                "index": f.index,
                "step": f.index + 1,
                "action": str(f.step),
                "kind": f.kind.value,
                "message": f.message,
                "false_preconditions": list(f.false_preconditions),
            }
        return out


def validate(task: Task, plan: Plan, state: State | None = None) -> ValidationReport:
    """Simulate ``plan`` from ``state`` (default: the initial state) and judge it.

    Never raises for a bad plan: unknown actions, wrong arity and unknown objects are
    reported as the failing step. With derived predicates each step is judged on the state
    closed under the axioms (``Task.derive``), and a false derived precondition is reported
    like any other; states carry basic atoms only.
    """
    axioms = task.axioms  # None without derived predicates: each derivation is skipped
    current = task.init if state is None else state
    if axioms is not None:
        current = axioms.basic(current)
    cost = 0
    for index, step in enumerate(plan.steps):
        try:
            action = task.ground(step.name, step.args)
        except GroundingError as exc:
            failure = _bad_step(task, index, step, exc)
            return ValidationReport(False, index, cost, failure, (), current)
        full = current if axioms is None else axioms.derive(current)
        if not action.applicable(full):
            missing = action.false_preconditions(full)
            failure = StepFailure(
                index,
                step,
                FailureKind.PRECONDITION,
                "false preconditions " + " ".join(missing),
                missing,
            )
            return ValidationReport(False, index, cost, failure, (), current)
        current = action.apply_unchecked(full)
        if axioms is not None:
            # Actions never change derived atoms: drop the ones carried over from ``full``.
            current = axioms.basic(current)
        cost += action.cost
    full = current if axioms is None else axioms.derive(current)
    unmet = tuple(lit for lit in task.goal if (lit.atom in full) is not lit.positive)
    cond_false = task.goal_condition is not None and not task.goal_condition.holds(full)
    return ValidationReport(
        not unmet and not cond_false, len(plan.steps), cost, None, unmet, current, cond_false
    )


def _bad_step(task: Task, index: int, step: PlanStep, exc: GroundingError) -> StepFailure:
    kind = FailureKind.UNKNOWN_ACTION if step.name not in task.schemas else FailureKind.BAD_STEP
    return StepFailure(index, step, kind, str(exc))
