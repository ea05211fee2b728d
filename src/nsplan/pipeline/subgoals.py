"""The subgoal loop: plan each subgoal from the reached state, re-split or fall back on failure.

Sub-problem ``P_i = (s_i, S_{i+1})`` goes to the subgoal planner; its plan is applied to
``s_i`` and the reached state must satisfy the subgoal before the next one starts. A
sub-problem the subgoal planner cannot finish within its budget is decomposed again from
``s_i`` by the re-decomposer and its parts are solved in turn, up to ``max_depth`` levels;
what is still unsolved goes to the fallback planner. An intermediate subgoal proven
unreachable is skipped, and a dead end left by the previous sub-plan is backtracked out of;
with ``rescue`` on, a dead end that backtracking did not undo makes the loop plan the goal
undivided from the last state that is no dead end.
Everything is booked in the run's ``SolveRun`` (``nsplan.pipeline.trace``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.base import Decomposer, Decomposition
from nsplan.errors import LLMError, NsplanError
from nsplan.model import Literal, holds_all, validate
from nsplan.pipeline.trace import SolveRun, jsonable
from nsplan.planners.base import Budget, PlanResult, Status
from nsplan.planners.bitset import relaxed_atoms
from nsplan.planners.subproblem import make_subtask

if TYPE_CHECKING:
    from nsplan.model import State
    from nsplan.planners.base import Planner

__all__ = ["SubgoalLoop"]

#: Planner statuses after which re-decomposing the sub-problem may help.
_SPLITTABLE = frozenset(
    {Status.TIMEOUT, Status.OUT_OF_MEMORY, Status.UNSOLVED_INCOMPLETE, Status.ERROR}
)

Subgoal = tuple[Literal, ...]


class SubgoalLoop:
    """Solve subgoals in turn with ``subgoal_planner``; re-split, fall back, backtrack.

    The options are ``NeuroSymbolicPlanner``'s (see there); the loop keeps no state of its
    own between calls: everything a call learns goes to the ``SolveRun`` it is given.
    """

    def __init__(
        self,
        subgoal_planner: Planner,
        redecomposer: Decomposer,
        *,
        fallback: Planner | None,
        max_depth: int,
        subgoal_time_s: float | None,
        backtracks: int,
        decomposition_share: float | None,
        clock: Callable[[], float],
        rescue: bool = False,
    ) -> None:
        self.subgoal_planner = subgoal_planner
        self.redecomposer = redecomposer
        self.fallback = fallback
        self.max_depth = max_depth
        self._subgoal_time_s = subgoal_time_s
        self._backtracks = backtracks
        self.decomposition_share = decomposition_share
        self._clock = clock
        self.rescue = rescue

    def run_sequence(
        self, run: SolveRun, init: State, subgoals: tuple[Subgoal, ...]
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
            reached = self.achieve(run, states[-1], subgoals[i], depth=0, parent=None)
            if reached is not None:
                states.append(reached)
                marks.append(mark)
                i += 1
                continue
            dead_end = any(
                run.status_of.get(k) is Status.UNSOLVABLE for k in range(first, len(run.subgoals))
            )
            if dead_end and i < len(subgoals) - 1:
                # An intermediate subgoal proven unreachable from here is useless: skip it
                # (a model's conjunction of individually reachable but jointly impossible
                # literals ends here) and go on from the same state.
                run.subgoals[first]["action"] = "skipped"
                run.subgoals[first]["reason"] = "proven unreachable from this state"
                run.clear_failure()
                i += 1
                continue
            if not (dead_end and marks and backtracks < self._backtracks):
                if dead_end and self.rescue and i == len(subgoals) - 1:
                    return self._undivided(run, states, marks, subgoals[-1])
                return None
            backtracks += 1
            undo = marks.pop()
            del run.plans[undo:]
            del run.statuses[undo:]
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
            run.clear_failure()
            run.backtracks += 1
        return states[-1]

    def _undivided(
        self, run: SolveRun, states: list[State], marks: list[int], goal: Subgoal
    ) -> State | None:
        """Plan the goal undivided from the last state that is no dead end (the rescue).

        The sub-plans that led into the dead end are undone back to the latest reached
        state from which the goal is still reachable ignoring deletes, and the goal is
        planned from there in one piece by the subgoal planner (then, if that fails too,
        from the initial state), so decomposing never loses a problem that the undivided
        planner solves within the time left. Each attempt is a subgoal record of its own
        (``action`` "undivided") and counted in ``run.rescues``.
        """
        # The latest such state only: each check grounds a sub-problem.
        last = next(
            (k for k in range(len(states) - 1, 0, -1) if _may_reach(run, states[k], goal)), 0
        )
        for k in dict.fromkeys([last, 0]):
            if k < len(marks):  # undo the sub-plans made after states[k]
                del run.plans[marks[k] :]
                del run.statuses[marks[k] :]
            run.clear_failure()
            run.rescues += 1
            first = len(run.subgoals)
            reached = self.achieve(run, states[k], goal, depth=self.max_depth, parent=None)
            run.subgoals[first]["rescue"] = (
                f"the goal planned undivided from the state after {k} sub-plan(s): the "
                "sub-plans after it led into a dead end"
            )
            if reached is not None:
                return reached
        return None

    def decomposition_time(self, run: SolveRun) -> float | None:
        """Return the seconds a decomposition may spend now: what is left, or its share."""
        left = run.remaining()
        share = self.decomposition_share
        if share is None or run.limit_s is None or left is None:
            return left
        return min(left, share * run.limit_s)

    def decompose(
        self, run: SolveRun, decomposer: Decomposer, state: State, goal: Subgoal
    ) -> Decomposition | None:
        """Decompose ``goal`` from ``state``; None (a recorded failure) if that fails.

        With a decomposition share, the undivided goal can be planned without the
        decomposition, so a model that fails or runs out of its share is a recorded
        fallback to the undivided goal, not a failure.
        """
        t0 = self._clock()
        left = run.remaining()
        time_s = self.decomposition_time(run)
        undivided_ok = self.decomposition_share is not None
        try:
            if left is not None and left <= 0:
                run.fail("decomposition", "time limit reached before decomposition", timed_out=True)
                return None
            dec = decomposer.decompose(run.task, state, goal, Budget(time_s=time_s))
        except LLMError as exc:
            if not undivided_ok:
                reason = f"{decomposer.name}: {exc}"
                run.fail("decomposition", reason, timed_out=_mentions_timeout(reason))
                return None
            run.fallbacks.append(
                f"decomposition ({decomposer.name}): the model failed: used the undivided goal"
            )
            return Decomposition(
                (tuple(goal),), {"decomposer": decomposer.name, "error": str(exc)}, ok=False
            )
        except NsplanError as exc:
            reason = f"{decomposer.name}: {exc}"
            run.fail("decomposition", reason, timed_out=_mentions_timeout(reason))
            return None
        finally:
            run.time_decomposition += self._clock() - t0
        if dec.timed_out and not undivided_ok:
            reason = f"{decomposer.name}: time limit reached during decomposition"
            run.fail("decomposition", reason, timed_out=True)
            return None
        if dec.timed_out:
            run.fallbacks.append(
                f"decomposition ({decomposer.name}): its time share "
                f"({time_s or 0:.1f} s) ran out: used the undivided goal"
            )
        elif not dec.ok:
            run.fallbacks.append(f"decomposition ({decomposer.name}): used the undivided goal")
        return dec

    def achieve(
        self, run: SolveRun, state: State, subgoal: Subgoal, depth: int, parent: int | None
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
            reason = f"{label}: time limit reached before it was planned"
            run.fail("planning", reason, timed_out=True)
            return None
        planner = self.subgoal_planner
        reached, status = self._plan(run, planner, state, subgoal, self._time_for(left, depth), rec)
        run.status_of[rec["id"]] = status
        if reached is not None:
            return reached
        if status is Status.UNSOLVABLE and state == run.task.init:
            # Part of the goal unreachable from the initial state: the task has no plan.
            run.proven_unsolvable |= set(subgoal) <= set(run.task.goal)
        if status in _SPLITTABLE and depth < self.max_depth:
            split, reached = self._resplit(run, state, subgoal, depth, rec)
            if split:
                return reached
        if self.fallback is not None and status is not Status.UNSOLVABLE:
            reached = self._fall_back(run, self.fallback, state, subgoal, rec, label)
            if reached is not None:
                return reached
        rec["action"] = "failed"
        message = rec.get("message", "")
        run.fail(
            "planning",
            f"{label} {' '.join(rec['goal'][:6])}{' ...' if len(subgoal) > 6 else ''}: "
            f"{rec.get('planner', '?')} {status.value}: {message}".rstrip(": "),
            timed_out=status is Status.TIMEOUT or _mentions_timeout(message),
        )
        return None

    def _time_for(self, left: float | None, depth: int) -> float | None:
        """Return a sub-problem's time: what is left, capped above the last level.

        The cap (``subgoal_time_s``, default half of what is left) keeps time for a
        re-decomposition; a sub-problem at the last level gets all that is left.
        """
        time_s = left
        if depth < self.max_depth:
            cap = self._subgoal_time_s
            if cap is None and left is not None:
                cap = left * 0.5
            if cap is not None:
                time_s = cap if time_s is None else min(time_s, cap)
        return time_s

    def _resplit(
        self, run: SolveRun, state: State, subgoal: Subgoal, depth: int, rec: dict[str, Any]
    ) -> tuple[bool, State | None]:
        """Decompose a sub-problem the planner could not finish and solve its parts in turn.

        Return whether it was split (in more than one part) and, if so, the state its parts
        reached (None: a part failed; no fallback is tried for the whole then).
        """
        dec = self.decompose(run, self.redecomposer, state, subgoal)
        if dec is None or len(dec.subgoals) <= 1:
            return False, None
        run.redecompositions += 1
        run.decompositions.append({"depth": depth + 1, "of": rec["id"], **dec.to_record()})
        rec["action"] = "redecomposed"
        current: State | None = state
        for part in dec.subgoals:
            assert current is not None  # noqa: S101 - the loop returns on None
            current = self.achieve(run, current, part, depth + 1, rec["id"])
            if current is None:
                return True, None
        return True, current

    def _fall_back(
        self,
        run: SolveRun,
        fallback: Planner,
        state: State,
        subgoal: Subgoal,
        rec: dict[str, Any],
        label: str,
    ) -> State | None:
        """Hand a subgoal the subgoal planner could not solve to the fallback planner."""
        run.fallback_subgoals += 1
        run.fallbacks.append(f"{label}: {fallback.name}")
        rec["fallback"] = {"planner": fallback.name}
        sub: dict[str, Any] = {}
        reached, _ = self._plan(run, fallback, state, subgoal, run.remaining(), sub)
        rec["fallback"].update(sub)
        if reached is not None:
            rec["action"] = "fallback"
        return reached

    def _plan(
        self,
        run: SolveRun,
        planner: Planner,
        state: State,
        subgoal: Subgoal,
        time_s: float | None,
        rec: dict[str, Any],
    ) -> tuple[State | None, Status]:
        """Call ``planner`` on the sub-problem and check its plan reaches the subgoal.

        Return the reached state (None on failure) and the status: the planner's, or
        ``ERROR`` for a plan that does not reach the subgoal.
        """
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
        fell_back = planner is self.fallback
        if result.details:
            rec["details"] = jsonable(dict(result.details))
        if result.fallback:  # the planner's own fallback (MCTS's symbolic one) was asked
            fell_back = True
            run.fallback_subgoals += 1
            run.fallbacks.append(f"subgoal {rec.get('id')}: {result.fallback}")
        if result.plan is None:
            return None, result.status
        report = validate(subtask, result.plan)
        rec["plan"] = [str(s) for s in result.plan]
        rec["length"] = len(result.plan)
        if not report.valid:
            rec["status"] = Status.ERROR.value
            rec["message"] = f"the sub-plan does not reach the subgoal: {report.describe()}"
            return None, Status.ERROR
        rec["action"] = "planned"
        rec["solved_by"] = "fallback" if fell_back else "model" if result.by_model else "symbolic"
        if not fell_back:
            if result.by_model:
                run.model_subgoals += 1
            else:
                run.symbolic_subgoals += 1
        run.plans.append(result.plan)
        run.statuses.append(result.status)
        return report.final_state, result.status


def _mentions_timeout(text: str) -> bool:
    """Tell whether another component's message says it ran out of time.

    Only for messages of planners and decomposers this loop does not type (an exception's
    text, a sub-planner's message); the loop's own time failures say so by value.
    """
    return "time limit" in text or "timeout" in text


def _may_reach(run: SolveRun, state: State, goal: Subgoal) -> bool:
    """Tell whether ``goal`` may be reachable from ``state``: true unless the delete
    relaxation proves it is not (derived predicates are not checked: always true)."""
    if run.task.domain.axioms:
        return True
    sub = make_subtask(run.task, state, goal, name=f"{run.task.name}-rescue")
    try:
        reachable = relaxed_atoms(sub)
    except NsplanError:
        return True
    return all(lit.atom in reachable for lit in goal if lit.positive)
