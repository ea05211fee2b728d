"""``NsplanValidator``: nsplan's plan validator as a unified-planning ``PlanValidator``.

The verdict is nsplan's (``nsplan.model.validate``, the simulation every nsplan plan goes
through), on the problem as UP's writer writes it, so a plan UP users hand in is judged
exactly as nsplan judges its own. Why a plan fails comes back in UP's terms: the first
inapplicable action (an unknown action or object is one too) or the unmet goals, with
nsplan's sentence in the log.
"""

from __future__ import annotations

from typing import Any

from unified_planning.engines import (
    Engine,
    FailedValidationReason,
    LogLevel,
    LogMessage,
    ValidationResult,
    ValidationResultStatus,
)
from unified_planning.engines.mixins import PlanValidatorMixin
from unified_planning.exceptions import UPException
from unified_planning.model.metrics import MinimizeActionCosts, MinimizeSequentialPlanLength
from unified_planning.plans import PlanKind

from nsplan.errors import ConfigError, NsplanError
from nsplan.model import FailureKind, validate
from nsplan.up.capabilities import NsplanKinds, unsupported_features
from nsplan.up.convert import translate

__all__ = ["NsplanValidator"]


class NsplanValidator(NsplanKinds, Engine, PlanValidatorMixin):  # type: ignore[misc]  # UP is untyped
    """Validate sequential plans of the problems nsplan supports; takes no parameters."""

    def __init__(self, **unknown: Any) -> None:
        Engine.__init__(self)
        if unknown:
            raise ConfigError(f"nsplan-validator takes no parameters, got {', '.join(unknown)}")

    @property
    def name(self) -> str:
        """Return the engine's name, as results show it."""
        return "nsplan-validator"

    @staticmethod
    def supports_plan(plan_kind: Any) -> bool:
        """Take sequential plans only: nsplan's plans are sequences of instantaneous steps."""
        return bool(plan_kind == PlanKind.SEQUENTIAL_PLAN)

    def _validate(self, problem: Any, plan: Any) -> Any:
        """Judge ``plan`` on ``problem``: VALID, or INVALID with the first reason.

        A problem or plan nsplan cannot read is UNKNOWN (UP's "cannot tell") with the reason
        in the log, also when UP's own check only warned (an engine named explicitly): a
        verdict on a problem nsplan could not read would be a guess.
        """
        features = unsupported_features(problem.kind)
        if features:
            return self._unknown(f"nsplan cannot validate problems with {', '.join(features)}")
        if plan.kind != PlanKind.SEQUENTIAL_PLAN:
            return self._unknown(f"nsplan validates sequential plans, not a {plan.kind.name}")
        try:
            translation = translate(problem)
            nsplan_plan = translation.plan_from_up(plan)
        except (NsplanError, UPException) as exc:
            return self._unknown(f"nsplan cannot read the problem or plan: {exc}")
        report = validate(translation.task, nsplan_plan)
        metrics = _metric_values(problem, report.cost) if report.valid else None
        if report.valid:
            status, reason, action = ValidationResultStatus.VALID, None, None
        elif report.kind is FailureKind.GOAL:
            status, reason, action = (
                ValidationResultStatus.INVALID,
                FailedValidationReason.UNSATISFIED_GOALS,
                None,
            )
        else:
            index = report.failure.index if report.failure is not None else 0
            status, reason, action = (
                ValidationResultStatus.INVALID,
                FailedValidationReason.INAPPLICABLE_ACTION,
                plan.actions[index],
            )
        level = LogLevel.INFO if report.valid else LogLevel.ERROR
        return ValidationResult(
            status,
            self.name,
            [LogMessage(level, report.describe())],
            metric_evaluations=metrics,
            reason=reason,
            inapplicable_action=action,
        )

    def _unknown(self, reason: str) -> Any:
        return ValidationResult(
            ValidationResultStatus.UNKNOWN, self.name, [LogMessage(LogLevel.ERROR, reason)]
        )


def _metric_values(problem: Any, cost: int) -> dict[Any, int] | None:
    """Return the value of the problem's one cost metric (None without one).

    nsplan's cost is what the written PDDL's ``total-cost`` sums: the action costs, or one
    per step for the plan-length metric, as UP's writer writes it.
    """
    metrics = list(problem.quality_metrics)
    if len(metrics) == 1 and isinstance(
        metrics[0], (MinimizeActionCosts, MinimizeSequentialPlanLength)
    ):
        return {metrics[0]: cost}
    return None
