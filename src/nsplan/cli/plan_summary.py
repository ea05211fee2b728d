"""The summary ``nsplan plan`` prints under its verdict: how the plan was made, or why not.

For a method that plans with the model, a valid plan is said to be *pure* (every action
from the model) or *assisted* (some sub-plans by a symbolic fallback or a re-split); failed
model calls are said even when a symbolic planner still found the plan, so that a plan
cannot hide a dead model server.
"""

from __future__ import annotations

from typing import Any, TextIO

from nsplan.planners import PlanResult
from nsplan.planners.base import SolvedBy

__all__ = ["print_summary"]


def print_summary(
    result: PlanResult,
    out: TextIO,
    plans_with_model: bool,
    model_name: str | None = None,
) -> None:
    """Print what ``nsplan plan`` found: the verdict, pure or assisted, stages, model use."""
    d = result.details
    s = result.stats
    verdict = "valid plan" if result.plan is not None else "no valid plan"
    length = f", {len(result.plan)} steps" if result.plan is not None else ""
    print(f"{verdict}{length} ({result.planner}, {result.wall_time_s:.2f} s)", file=out)
    if plans_with_model and result.plan is not None:
        # The paper's success for a model planner: every action from the model.
        if result.by_model:
            print("  pure: every action came from the model", file=out)
        else:
            by = result.solved_by or SolvedBy()
            print(
                "  assisted, not pure: "
                f"{by.fallback} sub-plan(s) by a symbolic fallback, "
                f"{by.resplit} subgoal(s) re-split, {by.model} by the model",
                file=out,
            )
    if s:
        times = ", ".join(
            f"{stage} {s.get(f'time_{stage}_s', 0):.2f} s"
            for stage in ("decomposition", "planning", "validation")
        )
        print(
            f"  subgoals {int(s.get('subgoals', 0))}, "
            f"re-decompositions {int(s.get('redecompositions', 0))}, {times}",
            file=out,
        )
        if s.get("llm_calls"):
            print(
                f"  model: {int(s['llm_calls'])} calls, {int(s['prompt_tokens'])}+"
                f"{int(s['completion_tokens'])} tokens, {s['llm_time_s']:.2f} s",
                file=out,
            )
    _model_errors(d.get("model_errors") or [], s, result, out, plans_with_model, model_name)
    if result.fallback:
        print(f"  fallback: {result.fallback}", file=out)
    if result.plan is None:
        # A planner without stages (CoT) failed at planning: its plan did not validate.
        print(f"  failed stage: {result.failure_stage}: {result.failure_reason}", file=out)


def _model_errors(
    errors: list[dict[str, str]],
    stats: Any,
    result: PlanResult,
    out: TextIO,
    plans_with_model: bool,
    model_name: str | None,
) -> None:
    """Say that model calls failed: a plan from a symbolic planner must not hide a dead model."""
    if not errors:
        return
    first = errors[0].get("message", "")
    where = f"{model_name}: {first}" if model_name else first
    who = "symbolic fallback" if plans_with_model else "symbolic planner"
    then = f"the plan came from the {who}" if result.plan is not None else "no plan"
    if not stats or not stats.get("llm_calls"):
        print(f"  model: unreachable ({where}); {then}", file=out)
    else:
        print(f"  model: {len(errors)} call(s) failed (first: {where})", file=out)
