"""The neuro-symbolic planner: decompose, plan each subgoal from the reached state, validate.

This is the paper's pipeline after formulation (sections III-B, III-C, IV): a decomposer
turns the goal into ordered subgoals; the subgoal planner (any ``Planner``: Fast Downward,
the in-process search, MCTS) solves each sub-problem ``P_i = (s_i, S_{i+1})``; its plan is
applied to ``s_i`` and the reached state must satisfy the subgoal before it starts the next
sub-problem. The paper's "multi-level" decomposition is read as: a sub-problem the subgoal
planner cannot finish within its budget is decomposed again from ``s_i`` (by the
re-decomposer: the agenda by default) and its parts are solved in turn, up to
``max_depth`` levels. Success is never the planner's word: the joined plan is validated on
the original problem.

Budget. With ``decomposition_share`` set (a method whose undivided goal a symbolic planner
can take), the decomposition may spend at most that share of the time limit, passed to the
decomposer as its budget and so as a ``Deadline`` on its model calls; a decomposition that
runs out of it, or whose model cannot be reached, is replaced by the undivided goal and
recorded as a decomposition fallback, so planning keeps the rest. Without it (the paper's
MCTS planner without a fallback) the decomposition may use the whole budget and running out
fails the run. ``trace["budget"]`` records the split.

The whole method is a ``Planner`` itself, so the benchmark harness treats it like Fast
Downward. Its result carries the typed fields (``failure_stage``, ``failure_reason``,
``fallback``, ``by_model``, ``solved_by``, ``usage``: the ledger's delta during the call) and
the stats and details keys of the design contract (see ``STATS_KEYS`` and
``docs/pipeline.md`` for the trace schema). The subgoal loop is ``nsplan.pipeline.subgoals``,
the run's bookkeeping and trace ``nsplan.pipeline.trace``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.base import Decomposer, Decomposition
from nsplan.pipeline.aggregate import eliminate_actions, join_plans, validate_plan
from nsplan.pipeline.subgoals import SubgoalLoop
from nsplan.pipeline.trace import (
    STATS_KEYS,
    TRACE_SCHEMA,
    BudgetSplit,
    SolveRun,
    TraceHead,
    run_stats,
    run_trace,
)
from nsplan.planners.base import Budget, PlanResult, Status, UsageMark

if TYPE_CHECKING:
    from nsplan.llm import UsageLedger
    from nsplan.model import Plan, State, Task
    from nsplan.pipeline.improve import Improvement, PlanImprover
    from nsplan.planners.base import ModelUsage, Planner

__all__ = ["DECOMPOSITION_SHARE", "STATS_KEYS", "TRACE_SCHEMA", "NeuroSymbolicPlanner"]

#: The share of the time limit a decomposition may spend when the undivided goal can be
#: planned without it (a symbolic subgoal planner or fallback). A quarter: the decomposition
#: is one or two model calls (an answer and a re-ask), and planning, model sampling included,
#: is where more time decides between solved and not; the symbolic planner on the undivided
#: goal is the answer when the model is too slow.
DECOMPOSITION_SHARE = 0.25


class NeuroSymbolicPlanner:
    """Decompose the goal, solve each subgoal with ``subgoal_planner``, join and validate.

    ``subgoal_time_s`` caps each sub-problem's time (default: half of what is left, so a
    re-decomposition still has time; a sub-problem at the last level gets all of it).
    ``fallback`` solves a subgoal that the subgoal planner and re-decomposition could not
    (counted in ``fallback_subgoals`` and named in ``PlanResult.fallback``, so pure and
    assisted success stay apart). ``eliminate`` removes redundant steps from the joined plan
    before validation. ``val`` is a VAL binary whose verdict must agree.
    ``rescue``: when a dead end is left that backtracking did not undo, plan the goal
    undivided from the last state that is no dead end (nsplan's; the paper has no such
    step). ``decomposition_share`` (in (0, 1], or None) bounds the decomposition's time when the
    undivided goal can be planned without it (see the module docstring). ``ledger`` is the
    method's usage ledger: the result's usage is what it booked during the call (None
    without one). ``improver`` (a ``PlanImprover``, or None) re-plans windows of the
    validated plan within its share of the time left (stats ``improved_steps``,
    ``time_improvement_s``; the trace's ``improvement``).
    """

    def __init__(
        self,
        decomposer: Decomposer,
        subgoal_planner: Planner,
        *,
        max_depth: int = 2,
        redecomposer: Decomposer | None = None,
        subgoal_time_s: float | None = None,
        fallback: Planner | None = None,
        backtracks: int = 3,
        rescue: bool = False,
        pre_ground: bool = True,
        eliminate: bool = True,
        val: str | None = None,
        ledger: UsageLedger | None = None,
        name: str = "symbolic",
        decomposition_share: float | None = None,
        improver: PlanImprover | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if max_depth < 0:
            raise ValueError(f"max_depth must be >= 0, got {max_depth}")
        if decomposition_share is not None and not 0.0 < decomposition_share <= 1.0:
            raise ValueError(f"decomposition_share must be in (0, 1], got {decomposition_share}")
        if redecomposer is None:
            from nsplan.decomposition.agenda import AgendaDecomposer

            redecomposer = AgendaDecomposer(clock=clock)
        self.decomposer = decomposer
        self._loop = SubgoalLoop(
            subgoal_planner,
            redecomposer,
            fallback=fallback,
            max_depth=max_depth,
            subgoal_time_s=subgoal_time_s,
            backtracks=backtracks,
            decomposition_share=decomposition_share,
            clock=clock,
            rescue=rescue,
        )
        self._pre_ground = pre_ground
        self._eliminate = eliminate
        self._improver = improver
        self._val = val
        self._ledger = ledger
        self._name = name
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the method's record name."""
        return self._name

    @property
    def subgoal_planner(self) -> Planner:
        """Return the planner of each sub-problem."""
        return self._loop.subgoal_planner

    @property
    def redecomposer(self) -> Decomposer:
        """Return the decomposer of a sub-problem the subgoal planner could not finish."""
        return self._loop.redecomposer

    @property
    def decomposition_share(self) -> float | None:
        """Return the share of the time limit a decomposition may spend (None: all of it)."""
        return self._loop.decomposition_share

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Plan ``task`` by decomposition within ``budget``; success means a validated plan."""
        start = self._clock()
        mark = UsageMark.of(self._ledger) if self._ledger is not None else None
        deadline = None if budget.time_s is None else start + budget.time_s
        run = SolveRun(task, deadline, budget.time_s, budget.memory_mb, self._clock)
        # Ground once here: sub-tasks made from this task share its static grounding, so
        # each sub-problem only recomputes relaxed reachability (see Task.with_problem).
        # Fast Downward alone on the whole task grounds for itself: no need then.
        if self._pre_ground:
            task.ground_all()
        decomposition = self._loop.decompose(run, self.decomposer, task.init, task.goal)
        state: State | None = None
        if decomposition is not None:
            run.decompositions.append({"depth": 0, **decomposition.to_record()})
            state = self._loop.run_sequence(run, task.init, decomposition.subgoals)
        t_val = self._clock()
        plan = join_plans(run.plans)
        verdict: dict[str, Any] | None = None
        raw_length = len(plan)
        if state is not None:
            if self._eliminate:
                plan = eliminate_actions(task, plan)
            verdict = validate_plan(task, plan, self._val)
            if not verdict["valid"]:
                run.fail("validation", verdict["describe"])
        time_validation = self._clock() - t_val
        valid = verdict is not None and bool(verdict["valid"])
        improvement = None
        if valid and verdict is not None and self._improver is not None:
            plan, verdict, improvement = self._improve(self._improver, run, task, plan, verdict)
        usage = self._usage(run, mark)
        stats = run_stats(run, time_validation, usage)
        stats["improved_steps"] = improvement.improved_steps if improvement is not None else 0
        stats["time_improvement_s"] = improvement.time_s if improvement is not None else 0.0
        trace = run_trace(
            self._head(run),
            run,
            plan if valid else None,
            raw_length,
            verdict,
            stats,
            improvement.to_record() if improvement is not None else None,
        )
        optimal = valid and self._optimal(run, task, decomposition, plan)
        return self._result(
            run, start, plan if valid else None, verdict, stats, trace, usage, optimal=optimal
        )

    def _improve(
        self,
        improver: PlanImprover,
        run: SolveRun,
        task: Task,
        plan: Plan,
        verdict: dict[str, Any],
    ) -> tuple[Plan, dict[str, Any], Improvement]:
        """Improve the validated plan within the improver's share of the time left.

        The improver validates its plan itself; the verdict is made again for the improved
        plan (VAL's too when given), and should that ever fail the validated plan is kept.
        """
        t0 = self._clock()
        improvement = improver.improve(task, plan, improver.allowance(run.limit_s, run.remaining()))
        if improvement.plan is not plan:
            better = validate_plan(task, improvement.plan, self._val)
            if better["valid"]:
                plan, verdict = improvement.plan, better
            else:
                improvement = replace(improvement, plan=plan, stopped="invalid")
        return plan, verdict, replace(improvement, time_s=self._clock() - t0)

    def _usage(self, run: SolveRun, mark: UsageMark | None) -> ModelUsage | None:
        """Read what the ledger booked during this run; keep this run's failed calls."""
        if self._ledger is None or mark is None:
            return None
        usage = mark.usage(self._ledger)
        # The ledger may be shared: only this run's errors, of those it keeps.
        kept = self._ledger.errors()
        new = min(usage.errors, len(kept))
        run.model_errors = [e.to_record() for e in kept[len(kept) - new :]]
        return usage

    def _optimal(
        self, run: SolveRun, task: Task, decomposition: Decomposition | None, plan: Plan
    ) -> bool:
        """Tell whether the validated plan is optimal.

        One sub-problem that is the whole task, solved optimally and kept as it was (Fast
        Downward alone with an optimal alias): the plan is optimal, say so.
        """
        return (
            run.statuses == [Status.SOLVED_OPTIMAL]
            and decomposition is not None
            and tuple(decomposition.subgoals[-1]) == tuple(task.goal)
            and len(decomposition.subgoals) == 1
            and plan == run.plans[0]
        )

    def _result(
        self,
        run: SolveRun,
        start: float,
        plan: Plan | None,
        verdict: dict[str, Any] | None,
        stats: dict[str, int | float],
        trace: dict[str, Any],
        usage: ModelUsage | None,
        *,
        optimal: bool,
    ) -> PlanResult:
        """Build the result: a validated plan, or the run's first failure."""
        valid = plan is not None
        fallback = "; ".join(run.fallbacks) if run.fallbacks else None
        solved_by = run.solved_by()
        details = {
            "trace": trace,
            "failure_stage": None if valid else run.failure_stage,
            "failure_reason": None if valid else run.failure_reason,
            "fallback": fallback,
            # Failed model calls (a server that could not be reached names itself here).
            "model_errors": run.model_errors,
            "solved_by": solved_by.to_record(),
        }
        wall = self._clock() - start
        common: dict[str, Any] = {
            "wall_time_s": wall,
            "planner_time_s": wall,
            "stats": stats,
            "planner": self._name,
            "config": self._config(),
            "details": details,
            "fallback": fallback,
            "solved_by": solved_by,
            "usage": usage,
        }
        if plan is not None:
            return PlanResult(
                Status.SOLVED_OPTIMAL if optimal else Status.SOLVED_SATISFICING,
                plan=plan,
                by_model=run.by_model(),
                cost=float(verdict["nsplan"]["cost"]) if verdict else None,
                **common,
            )
        status = Status.TIMEOUT if run.failure_timed_out else Status.UNSOLVED_INCOMPLETE
        if run.proven_unsolvable:
            status = Status.UNSOLVABLE
        return PlanResult(
            status,
            message=f"{run.failure_stage}: {run.failure_reason}",
            failure_stage=run.failure_stage,
            failure_reason=run.failure_reason,
            **common,
        )

    def _head(self, run: SolveRun) -> TraceHead:
        return TraceHead(
            self._name,
            self._config(),
            BudgetSplit(run.limit_s, self._loop.decomposition_share),
            self._ledger.to_record() if self._ledger is not None else None,
        )

    def _config(self) -> str:
        return (
            f"decomposer={self.decomposer.name},planner={self.subgoal_planner.name},"
            f"max_depth={self._loop.max_depth}"
        )
