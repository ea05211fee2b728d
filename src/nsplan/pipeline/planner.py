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
Downward. Its result carries the stats and details keys of the design contract (see
``STATS_KEYS`` and ``docs/readme/pipeline.md`` for the trace schema).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.base import Decomposer, Decomposition
from nsplan.errors import LLMError, NsplanError
from nsplan.model import Literal, Plan, holds_all, validate
from nsplan.pipeline.aggregate import eliminate_actions, join_plans, validate_plan
from nsplan.planners import Budget, PlanResult, Status, make_subtask

if TYPE_CHECKING:
    from nsplan.llm import StageUsage, UsageLedger
    from nsplan.model import State, Task
    from nsplan.planners import Planner

__all__ = ["DECOMPOSITION_SHARE", "STATS_KEYS", "TRACE_SCHEMA", "NeuroSymbolicPlanner"]

#: The share of the time limit a decomposition may spend when the undivided goal can be
#: planned without it (a symbolic subgoal planner or fallback). A quarter: the decomposition
#: is one or two model calls (an answer and a re-ask), and planning, model sampling included,
#: is where more time decides between solved and not; the symbolic planner on the undivided
#: goal is the answer when the model is too slow.
DECOMPOSITION_SHARE = 0.25

TRACE_SCHEMA = "nsplan.pipeline.trace/1"
STATS_KEYS = (
    "subgoals",
    "time_decomposition_s",
    "time_planning_s",
    "time_validation_s",
    "llm_calls",
    "prompt_tokens",
    "completion_tokens",
    "llm_time_s",
    "model_subgoals",
    "symbolic_subgoals",
    "fallback_subgoals",
    "redecompositions",
)
#: Planner statuses after which re-decomposing the sub-problem may help.
_SPLITTABLE = frozenset(
    {Status.TIMEOUT, Status.OUT_OF_MEMORY, Status.UNSOLVED_INCOMPLETE, Status.ERROR}
)


@dataclass
class _Run:
    """Mutable bookkeeping of one ``solve`` call (never shared between calls)."""

    task: Task
    deadline: float | None
    limit_s: float | None
    memory_mb: int | None
    clock: Callable[[], float]
    subgoals: list[dict[str, Any]] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)
    statuses: list[Status] = field(default_factory=list)
    decompositions: list[dict[str, Any]] = field(default_factory=list)
    time_decomposition: float = 0.0
    time_planning: float = 0.0
    fallback_subgoals: int = 0
    #: Sub-plans made by the subgoal planner itself, by who made their actions.
    model_subgoals: int = 0
    symbolic_subgoals: int = 0
    redecompositions: int = 0
    backtracks: int = 0
    fallbacks: list[str] = field(default_factory=list)
    failure_stage: str | None = None
    failure_reason: str | None = None
    #: Failed model calls of this run (from the ledger), by stage.
    model_errors: list[dict[str, str]] = field(default_factory=list)

    def remaining(self) -> float | None:
        return None if self.deadline is None else self.deadline - self.clock()

    def fail(self, stage: str, reason: str) -> None:
        if self.failure_stage is None:
            self.failure_stage, self.failure_reason = stage, reason


class NeuroSymbolicPlanner:
    """Decompose the goal, solve each subgoal with ``subgoal_planner``, join and validate.

    ``subgoal_time_s`` caps each sub-problem's time (default: half of what is left, so a
    re-decomposition still has time; a sub-problem at the last level gets all of it).
    ``fallback`` solves a subgoal that the subgoal planner and re-decomposition could not
    (counted in ``fallback_subgoals`` and named in ``details["fallback"]``, so pure and
    assisted success stay apart). ``eliminate`` removes redundant steps from the joined plan
    before validation. ``val`` is a VAL binary whose verdict must agree.
    ``decomposition_share`` (in (0, 1], or None) bounds the decomposition's time when the
    undivided goal can be planned without it (see the module docstring).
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
        pre_ground: bool = True,
        eliminate: bool = True,
        val: str | None = None,
        ledger: UsageLedger | None = None,
        name: str = "symbolic",
        decomposition_share: float | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if max_depth < 0:
            raise ValueError(f"max_depth must be >= 0, got {max_depth}")
        if decomposition_share is not None and not 0.0 < decomposition_share <= 1.0:
            raise ValueError(f"decomposition_share must be in (0, 1], got {decomposition_share}")
        self._decomposition_share = decomposition_share
        if redecomposer is None:
            from nsplan.decomposition.agenda import AgendaDecomposer

            redecomposer = AgendaDecomposer(clock=clock)
        self.decomposer = decomposer
        self.subgoal_planner = subgoal_planner
        self.redecomposer = redecomposer
        self._max_depth = max_depth
        self._subgoal_time_s = subgoal_time_s
        self._fallback = fallback
        self._backtracks = backtracks
        self._pre_ground = pre_ground
        self._eliminate = eliminate
        self._val = val
        self._ledger = ledger
        self._name = name
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the method's record name."""
        return self._name

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Plan ``task`` by decomposition within ``budget``; success means a validated plan."""
        start = self._clock()
        usage_before = self._ledger.total() if self._ledger is not None else None
        errors_before = self._ledger.error_count if self._ledger is not None else 0
        deadline = None if budget.time_s is None else start + budget.time_s
        run = _Run(task, deadline, budget.time_s, budget.memory_mb, self._clock)
        # Ground once here: sub-tasks made from this task share its static grounding, so
        # each sub-problem only recomputes relaxed reachability (see Task.with_problem).
        # Fast Downward alone on the whole task grounds for itself: no need then.
        if self._pre_ground:
            task.ground_all()
        decomposition = self._decompose(run, self.decomposer, task.init, task.goal)
        state: State | None = None
        if decomposition is not None:
            run.decompositions.append({"depth": 0, **decomposition.to_record()})
            state = self._run_sequence(run, task.init, decomposition.subgoals)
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
        if self._ledger is not None:  # the ledger may be shared: only this run's errors
            new = self._ledger.error_count - errors_before
            kept = self._ledger.errors()
            run.model_errors = [e.to_record() for e in kept[len(kept) - min(new, len(kept)) :]]
        stats = self._stats(run, time_validation, usage_before)
        trace = self._trace(run, task, plan if valid else None, raw_length, verdict, stats)
        details = {
            "trace": trace,
            "failure_stage": None if valid else run.failure_stage,
            "failure_reason": None if valid else run.failure_reason,
            "fallback": "; ".join(run.fallbacks) if run.fallbacks else None,
            # Failed model calls (a server that could not be reached names itself here).
            "model_errors": run.model_errors,
        }
        wall = self._clock() - start
        # The paper's pure success: every sub-plan's actions came from the model, none from a
        # symbolic planner, no failed subgoal re-split or handed to a fallback.
        by_model = (
            valid
            and run.model_subgoals > 0
            and run.symbolic_subgoals == 0
            and run.fallback_subgoals == 0
            and run.redecompositions == 0
        )
        details["solved_by"] = {
            "model": run.model_subgoals,
            "symbolic": run.symbolic_subgoals,
            "fallback": run.fallback_subgoals,
            "resplit": run.redecompositions,
        }
        if valid:
            # One sub-problem that is the whole task, solved optimally and kept as it was
            # (Fast Downward alone with an optimal alias): the plan is optimal, say so.
            optimal = (
                run.statuses == [Status.SOLVED_OPTIMAL]
                and decomposition is not None
                and tuple(decomposition.subgoals[-1]) == tuple(task.goal)
                and len(decomposition.subgoals) == 1
                and plan == run.plans[0]
            )
            return PlanResult(
                Status.SOLVED_OPTIMAL if optimal else Status.SOLVED_SATISFICING,
                plan=plan,
                by_model=by_model,
                cost=float(verdict["nsplan"]["cost"]) if verdict else None,
                wall_time_s=wall,
                planner_time_s=wall,
                stats=stats,
                planner=self._name,
                config=self._config(),
                details=details,
            )
        status = Status.TIMEOUT if _timed_out(run) else Status.UNSOLVED_INCOMPLETE
        return PlanResult(
            status,
            wall_time_s=wall,
            planner_time_s=wall,
            stats=stats,
            planner=self._name,
            config=self._config(),
            message=f"{run.failure_stage}: {run.failure_reason}",
            details=details,
        )

    # -- stages -------------------------------------------------------------------------
    def _run_sequence(
        self, run: _Run, init: State, subgoals: tuple[tuple[Literal, ...], ...]
    ) -> State | None:
        """Solve the top-level subgoals in turn, backtracking out of dead ends.

        An intermediate subgoal proven unreachable from the reached state is skipped
        (recorded). A sub-plan that reaches its subgoal can still leave a state from which a
        later subgoal is unreachable (in barman-new, a shaker filled with a mix no cocktail
        uses). When subgoal ``i`` is proven unsolvable from the reached state, the sub-plan
        of subgoal ``i - 1`` is undone and subgoal ``i`` is planned directly from the state
        before it (the two merged), up to ``backtracks`` times per run; each is recorded.
        """
        states: list[State] = [init]
        marks: list[int] = []
        i = 0
        backtracks = 0
        while i < len(subgoals):
            mark = len(run.plans)
            first = len(run.subgoals)
            reached = self._achieve(run, states[-1], subgoals[i], depth=0, parent=None)
            if reached is not None:
                states.append(reached)
                marks.append(mark)
                i += 1
                continue
            dead_end = any(r.get("status") == Status.UNSOLVABLE.value for r in run.subgoals[first:])
            if dead_end and i < len(subgoals) - 1:
                # An intermediate subgoal proven unreachable from here is useless: skip it
                # (a model's conjunction of individually reachable but jointly impossible
                # literals ends here) and go on from the same state.
                run.subgoals[first]["action"] = "skipped"
                run.subgoals[first]["reason"] = "proven unreachable from this state"
                run.failure_stage = run.failure_reason = None
                i += 1
                continue
            if not (dead_end and marks and backtracks < self._backtracks):
                return None
            backtracks += 1
            del run.plans[marks.pop() :]
            states.pop()
            run.subgoals.append(
                {
                    "id": len(run.subgoals),
                    "parent": None,
                    "depth": 0,
                    "action": "backtracked",
                    "reason": f"subgoal {first} is unreachable from the state the previous "
                    "sub-plan left: that sub-plan is undone and the two subgoals merged",
                }
            )
            run.failure_stage = run.failure_reason = None
            run.backtracks += 1
        return states[-1]

    def _decomposition_time(self, run: _Run) -> float | None:
        """Return the seconds a decomposition may spend now: what is left, or its share."""
        left = run.remaining()
        share = self._decomposition_share
        if share is None or run.limit_s is None or left is None:
            return left
        return min(left, share * run.limit_s)

    def _decompose(
        self, run: _Run, decomposer: Decomposer, state: State, goal: tuple[Literal, ...]
    ) -> Decomposition | None:
        t0 = self._clock()
        left = run.remaining()
        time_s = self._decomposition_time(run)
        # With a share, the undivided goal can be planned without the decomposition.
        undivided_ok = self._decomposition_share is not None
        try:
            if left is not None and left <= 0:
                raise _OutOfTime()
            dec = decomposer.decompose(run.task, state, goal, Budget(time_s=time_s))
        except _OutOfTime:
            run.fail("decomposition", "time limit reached before decomposition")
            return None
        except LLMError as exc:
            if not undivided_ok:
                run.fail("decomposition", f"{decomposer.name}: {exc}")
                return None
            run.fallbacks.append(
                f"decomposition ({decomposer.name}): the model failed: used the undivided goal"
            )
            return Decomposition(
                (tuple(goal),), {"decomposer": decomposer.name, "error": str(exc)}, ok=False
            )
        except NsplanError as exc:
            run.fail("decomposition", f"{decomposer.name}: {exc}")
            return None
        finally:
            run.time_decomposition += self._clock() - t0
        if dec.timed_out and not undivided_ok:
            run.fail("decomposition", f"{decomposer.name}: time limit reached during decomposition")
            return None
        if dec.timed_out:
            run.fallbacks.append(
                f"decomposition ({decomposer.name}): its time share "
                f"({time_s or 0:.1f} s) ran out: used the undivided goal"
            )
        elif not dec.ok:
            run.fallbacks.append(f"decomposition ({decomposer.name}): used the undivided goal")
        return dec

    def _achieve(
        self, run: _Run, state: State, subgoal: tuple[Literal, ...], depth: int, parent: int | None
    ) -> State | None:
        """Reach ``subgoal`` from ``state``; return the reached state, or None on failure."""
        rec: dict[str, Any] = {
            "id": len(run.subgoals),
            "parent": parent,
            "depth": depth,
            "goal": [str(lit) for lit in subgoal],
        }
        run.subgoals.append(rec)
        label = f"subgoal {rec['id']} (depth {depth}, {len(subgoal)} literals)"
        if holds_all(subgoal, state):
            rec.update(action="skipped", reason="already holds", length=0, plan=[])
            return state
        left = run.remaining()
        if left is not None and left <= 0:
            rec.update(action="failed", reason="no time left")
            run.fail("planning", f"{label}: time limit reached before it was planned")
            return None
        time_s = left
        if depth < self._max_depth:
            cap = self._subgoal_time_s if self._subgoal_time_s is not None else None
            if cap is None and left is not None:
                cap = left * 0.5
            if cap is not None:
                time_s = cap if time_s is None else min(time_s, cap)
        result = self._plan(run, self.subgoal_planner, state, subgoal, time_s, rec)
        if result is not None:
            return result
        status = Status(rec["status"])
        if status in _SPLITTABLE and depth < self._max_depth:
            dec = self._decompose(run, self.redecomposer, state, subgoal)
            if dec is not None and len(dec.subgoals) > 1:
                run.redecompositions += 1
                run.decompositions.append({"depth": depth + 1, "of": rec["id"], **dec.to_record()})
                rec["action"] = "redecomposed"
                current: State | None = state
                for part in dec.subgoals:
                    assert current is not None
                    current = self._achieve(run, current, part, depth + 1, rec["id"])
                    if current is None:
                        return None
                return current
        if self._fallback is not None and status is not Status.UNSOLVABLE:
            run.fallback_subgoals += 1
            run.fallbacks.append(f"{label}: {self._fallback.name}")
            rec["fallback"] = {"planner": self._fallback.name}
            sub: dict[str, Any] = {}
            reached = self._plan(run, self._fallback, state, subgoal, run.remaining(), sub)
            rec["fallback"].update(sub)
            if reached is not None:
                rec["action"] = "fallback"
                return reached
        rec["action"] = "failed"
        run.fail(
            "planning",
            f"{label} {' '.join(rec['goal'][:6])}{' ...' if len(subgoal) > 6 else ''}: "
            f"{rec.get('planner', '?')} {rec['status']}: {rec.get('message', '')}".rstrip(": "),
        )
        return None

    def _plan(
        self,
        run: _Run,
        planner: Planner,
        state: State,
        subgoal: tuple[Literal, ...],
        time_s: float | None,
        rec: dict[str, Any],
    ) -> State | None:
        """Call ``planner`` on the sub-problem and check its plan reaches the subgoal."""
        t0 = self._clock()
        subtask = make_subtask(
            run.task, state, subgoal, name=f"{run.task.name}-sg{rec.get('id', 'f')}"
        )
        try:
            result = planner.solve(subtask, Budget(time_s=time_s, memory_mb=run.memory_mb))
        except NsplanError as exc:
            result = PlanResult(Status.ERROR, planner=planner.name, message=str(exc))
        run.time_planning += self._clock() - t0
        rec.update(
            planner=result.planner or planner.name,
            config=result.config,
            status=result.status.value,
            time_s=round(self._clock() - t0, 6),
            message=result.message,
        )
        fell_back = planner is self._fallback
        if result.details:
            rec["details"] = _jsonable(dict(result.details))
            if result.details.get("fallback"):
                fell_back = True
                run.fallback_subgoals += 1
                run.fallbacks.append(f"subgoal {rec.get('id')}: {result.details['fallback']}")
        if result.plan is None:
            return None
        report = validate(subtask, result.plan)
        rec["plan"] = [str(s) for s in result.plan]
        rec["length"] = len(result.plan)
        if not report.valid:
            rec["status"] = Status.ERROR.value
            rec["message"] = f"the sub-plan does not reach the subgoal: {report.describe()}"
            return None
        rec["action"] = "planned"
        rec["solved_by"] = "fallback" if fell_back else "model" if result.by_model else "symbolic"
        if not fell_back:
            if result.by_model:
                run.model_subgoals += 1
            else:
                run.symbolic_subgoals += 1
        run.plans.append(result.plan)
        run.statuses.append(result.status)
        return report.final_state

    # -- records ------------------------------------------------------------------------
    def _stats(
        self, run: _Run, time_validation: float, before: StageUsage | None
    ) -> dict[str, int | float]:
        calls = prompt = completion = 0
        llm_time = 0.0
        if self._ledger is not None and before is not None:
            after = self._ledger.total()
            calls = after.calls - before.calls
            prompt = after.prompt_tokens - before.prompt_tokens
            completion = after.completion_tokens - before.completion_tokens
            llm_time = after.wall_time_s - before.wall_time_s
        planned = sum(
            1 for r in run.subgoals if r.get("action") not in ("redecomposed", "backtracked")
        )
        return {
            "subgoals": planned,
            "time_decomposition_s": run.time_decomposition,
            "time_planning_s": run.time_planning,
            "time_validation_s": time_validation,
            "llm_calls": calls,
            "prompt_tokens": prompt,
            "completion_tokens": completion,
            "llm_time_s": llm_time,
            "model_subgoals": run.model_subgoals,
            "symbolic_subgoals": run.symbolic_subgoals,
            "fallback_subgoals": run.fallback_subgoals,
            "redecompositions": run.redecompositions,
            "backtracks": run.backtracks,
        }

    def _trace(
        self,
        run: _Run,
        task: Task,
        plan: Plan | None,
        raw_length: int,
        verdict: dict[str, Any] | None,
        stats: dict[str, int | float],
    ) -> dict[str, Any]:
        return {
            "schema": TRACE_SCHEMA,
            "method": self._name,
            "config": self._config(),
            "task": task.name,
            "domain": task.domain_name,
            "decompositions": run.decompositions,
            "subgoals": run.subgoals,
            "aggregation": {
                "joined_length": raw_length,
                "eliminated": raw_length - len(plan) if plan is not None else None,
            },
            "validation": verdict,
            "verdict": {
                "success": plan is not None,
                "plan_length": len(plan) if plan is not None else None,
                "plan": [str(s) for s in plan] if plan is not None else None,
                "failure_stage": None if plan is not None else run.failure_stage,
                "failure_reason": None if plan is not None else run.failure_reason,
            },
            "usage": self._ledger.to_record() if self._ledger is not None else None,
            "model_errors": run.model_errors,
            "budget": {
                "time_limit_s": run.limit_s,
                # None: the decomposition may use all the time left (no fallback).
                "decomposition_share": self._decomposition_share,
                "decomposition_s": None
                if self._decomposition_share is None or run.limit_s is None
                else self._decomposition_share * run.limit_s,
                "decomposition_used_s": run.time_decomposition,
                "planning_used_s": run.time_planning,
            },
            "stats": dict(stats),
        }

    def _config(self) -> str:
        return (
            f"decomposer={self.decomposer.name},planner={self.subgoal_planner.name},"
            f"max_depth={self._max_depth}"
        )


class _OutOfTime(Exception):
    pass


def _timed_out(run: _Run) -> bool:
    reason = run.failure_reason or ""
    return "time limit" in reason or "timeout" in reason


def _jsonable(value: Any) -> Any:
    """Return ``value`` with mappings and sequences turned into plain JSON types."""
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)
