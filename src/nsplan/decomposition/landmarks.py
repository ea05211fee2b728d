"""The landmark decomposer: the goal agenda's subgoals, refined by ordered fact landmarks.

The goal agenda (``agenda``) orders the goal literals; between two of its subgoals this
decomposer inserts, for each goal literal the next one adds, the *steps* that must hold
before it (``landmark_graph``: fact landmarks backchained on the delete relaxation as in
Hoffmann, Porteous and Sebastia 2004, a disjunctive landmark resolved to its cheapest
disjunct where no fact landmark exists), landmarks' landmarks first, up to ``depth``
levels below the goal. On Barman-new a cocktail in its shot glass becomes, at depth 1: the
shaker holding the cocktail, then shaken, then the cocktail poured; depth 3 adds a shot
holding each ingredient and the shaker holding both. On Gripper-new a delivery becomes a
gripper carrying the ball, then the ball delivered. Depth 1 is the default: on the paper
domains at n = 10 it gave plans as short or shorter than depth 3 in less time, since each
extra subgoal costs a planner call and commits to a disjunct early
(benchmarks/bench_landmarks.py).

Subgoals stay cumulative in the goal: each keeps the goal literals the agenda reached
before it, plus the step's facts, which are transient (a held ball is dropped later) and so
are not kept. A kept goal literal that a step seems to need undone is left out of that
step's subgoal, with a note (see ``_step_subgoal``), since asking for both would make the
subgoal unreachable. Steps that already hold are skipped
(``finish_subgoals``), and the last subgoal is the goal. Tasks the bitset masks cannot
express exactly (derived predicates, conditional effects, non-conjunctive conditions) get
the goal agenda's decomposition unchanged, the record saying so.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.agenda import AgendaDecomposer
from nsplan.decomposition.base import Decomposition, Subgoal, finish_subgoals
from nsplan.decomposition.landmark_graph import LandmarkFinder, Step, walk_steps
from nsplan.errors import ConfigError
from nsplan.model import Literal
from nsplan.planners.base import Budget
from nsplan.planners.bitset import BitsetTask, bits
from nsplan.planners.search import GREEDY, best_first

if TYPE_CHECKING:
    from nsplan.model import State, Task

__all__ = ["LandmarkDecomposer"]


class LandmarkDecomposer:
    """Refine the goal agenda's subgoals with ordered landmarks (see the module doc).

    ``depth``: how many levels of steps below each goal literal (1: only what must hold
    just before the literal is achieved). ``max_facts``: a cap on the facts whose steps are
    computed (each costs one relaxed closure over the actions); past it, and past the time
    budget, the remaining goal literals keep the agenda's subgoals as they are.
    ``max_states`` and ``dry_run_s`` cap each dry run (see ``_refine``).
    """

    def __init__(
        self,
        *,
        agenda: AgendaDecomposer | None = None,
        depth: int = 1,
        max_facts: int = 400,
        max_states: int = 1000,
        dry_run_s: float = 0.5,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if depth < 1:
            raise ConfigError(f"depth must be >= 1, got {depth}")
        if max_facts < 1:
            raise ConfigError(f"max_facts must be >= 1, got {max_facts}")
        if max_states < 1 or not dry_run_s > 0:
            raise ConfigError(
                f"max_states and dry_run_s must be positive: {max_states}, {dry_run_s}"
            )
        self._agenda = agenda if agenda is not None else AgendaDecomposer(clock=clock)
        self._depth = depth
        self._max_facts = max_facts
        self._max_states = max_states
        self._dry_run_s = dry_run_s
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the record name."""
        return "landmarks"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Return the agenda's cumulative subgoals with landmark steps before each one."""
        start = self._clock()
        goal = tuple(goal)
        deadline = None if budget.time_s is None else start + budget.time_s
        bt = BitsetTask(task.with_problem(init=state, goal=goal))
        reason = bt.unsupported()
        agenda = self._agenda.decompose(task, state, goal, budget)
        record: dict[str, Any] = {"decomposer": self.name, "agenda": agenda.to_record()}
        if reason is not None or not agenda.ok or agenda.timed_out:
            record["fallback"] = "agenda"
            record["reason"] = reason or "the goal agenda did not decompose"
            record["notes"] = [{"action": "fallback", "reason": record["reason"]}]
            record["time_s"] = self._clock() - start
            return Decomposition(agenda.subgoals, record, agenda.ok, agenda.timed_out)
        notes: list[dict[str, Any]] = []
        record["notes"] = notes
        subgoals, stats = self._refine(bt, agenda.subgoals, state, goal, deadline, notes)
        record.update(stats)
        out = finish_subgoals(subgoals, goal, state, notes)
        record["time_s"] = self._clock() - start
        return Decomposition(out, record)

    def _refine(
        self,
        bt: BitsetTask,
        agenda: Sequence[Subgoal],
        state: State,
        goal: Sequence[Literal],
        deadline: float | None,
        notes: list[dict[str, Any]],
    ) -> tuple[list[Subgoal], dict[str, Any]]:
        """Insert each agenda subgoal's steps before it; return the subgoals and counts.

        The steps of agenda subgoal ``k`` are found from an estimate of the state in which
        it will be planned: the end of a capped greedy search (the dry run) for subgoal
        ``k - 1`` from the estimate before it. Landmarks found from the initial state go
        stale once earlier subgoals have moved things (a block already cleared). Within an
        agenda subgoal of several new literals, each literal's steps come from a dry run to
        the literals before it (``_group``). After a failed dry run there is no estimate to
        check steps against, so the later agenda subgoals are kept as the agenda has them
        (noted ``stale``): a step checked against a state where its kept literals do not
        hold can ask for the impossible (a block held while another stands on it).
        """
        visited: list[int] = []

        def over() -> bool:
            if deadline is not None and self._clock() > deadline:
                return True
            return len(visited) >= self._max_facts

        out: list[Subgoal] = []
        walked: list[Step] = []
        capped = stale = False
        base: Subgoal = tuple(g for g in goal if g.holds(state))
        est = _Estimates(bt, _objects(goal), lambda at, sg: self._dry_run(bt, at, sg, deadline))
        finder = est.at(bt.mask(state))
        for target_subgoal in agenda:
            if over() or stale:
                capped |= not stale
                out.append(tuple(target_subgoal))
                continue
            before = len(walked)
            steps, end = self._group(finder, target_subgoal, base, over, walked, notes, est.advance)
            out.extend(steps)
            visited.extend(s.target for s in walked[before:])
            out.append(tuple(target_subgoal))
            base = tuple(target_subgoal)
            # No estimate to go on from once a dry run failed (later ones would fail too).
            moved = (
                end if end is None or target_subgoal is agenda[-1] else est.advance(end.state, base)
            )
            if moved is None:
                stale = True
            else:
                finder = moved  # the dry run's finder: its h_add is computed once
        notes.extend(est.notes)
        if stale:
            notes.append({"action": "stale", "reason": "later agenda subgoals kept unrefined"})
        if capped:
            notes.append({"action": "capped", "reason": "time or max_facts reached"})
        for step in walked:
            if step.unreachable:
                notes.append({"fact": str(Literal(bt.atoms[step.target])), "action": "unreachable"})
        orderings = {(fact, s.target) for s in walked for fact in bits(s.facts)}
        stats = {
            "landmarks": sum(s.facts.bit_count() for s in walked),
            "orderings": len(orderings),
            "disjunctive_choices": sum(1 for s in walked if s.chosen),
            "facts_examined": len(visited),
            "checked": sum(f.checked for f in est.finders),
            "refuted": sum(f.refuted for f in est.finders),
            "dry_runs": est.dry_runs,
            "landmark_depth": self._depth,
        }
        return out, stats

    def _group(
        self,
        finder: LandmarkFinder,
        target_subgoal: Subgoal,
        base: Subgoal,
        over: Callable[[], bool],
        walked: list[Step],
        notes: list[dict[str, Any]],
        advance: Callable[[int, Subgoal], LandmarkFinder | None],
    ) -> tuple[list[Subgoal], LandmarkFinder | None]:
        """Return the step subgoals before ``target_subgoal``, one new literal at a time.

        Each literal's steps are found from an estimate of the state after the literals
        before it (``advance``: a dry run), so that a step is checked against kept literals
        that really hold there (``_step_subgoal``): from the group's first state, a block
        about to be stacked on looks free to pick up. Also returns the finder of the last
        estimate, None when a dry run failed (the rest of the group is then kept as the
        agenda has it).
        """
        bt = finder.bt
        new = [lit for lit in target_subgoal if lit not in base and lit.positive]
        new = [lit for lit in new if lit.atom in bt.ids]
        out: list[Subgoal] = []
        seen: set[tuple[int, Subgoal]] = set()
        done: Subgoal = ()
        at: LandmarkFinder | None = finder
        for lit in new:
            if over() or at is None:
                break
            masks: list[int] = []
            walk_steps(at, bt.ids[lit.atom], self._depth, 0, over, walked, masks)
            for mask in masks:
                if (mask, done) not in seen:
                    seen.add((mask, done))
                    out.append(_step_subgoal(at, mask, base + done, notes) if mask else base + done)
            done += (lit,)
            if lit is not new[-1]:  # one literal of the agenda's group at a time
                if (0, done) not in seen:
                    seen.add((0, done))
                    out.append(base + done)
                at = advance(at.state, base + done)
        return out, at

    def _dry_run(
        self, bt: BitsetTask, state: int, subgoal: Subgoal, deadline: float | None
    ) -> int | None:
        """Return the end state of a capped greedy search from ``state`` to ``subgoal``."""
        target = copy.copy(bt)  # the same atoms and actions, another start and goal
        target.init = state
        target.goal_pos = bt.mask(lit.atom for lit in subgoal if lit.positive)
        target.goal_neg = bt.mask(lit.atom for lit in subgoal if not lit.positive)
        left = (
            self._dry_run_s if deadline is None else min(self._dry_run_s, deadline - self._clock())
        )
        if left <= 0:
            return None
        now = self._clock()
        _, plan, _ = best_first(
            target,
            GREEDY,
            deadline=now + left,
            clock=self._clock,
            max_states=self._max_states,
            stats={},
        )
        if plan is None:
            return None
        index = {(act.name, act.args): i for i, act in enumerate(bt.actions)}
        for step in plan:
            i = index[(step.name, step.args)]
            state = (state & bt.keep[i]) | bt.add[i]
        return state


class _Estimates:
    """The states subgoals are expected to be planned in, each with its landmark finder."""

    def __init__(
        self,
        bt: BitsetTask,
        objects: set[str],
        dry_run: Callable[[int, Subgoal], int | None],
    ) -> None:
        self._bt, self._objects, self._dry_run = bt, objects, dry_run
        self.finders: list[LandmarkFinder] = []
        self.notes: list[dict[str, Any]] = []
        self.dry_runs = 0

    def at(self, estimate: int) -> LandmarkFinder:
        """Return a finder on ``estimate``."""
        self.finders.append(LandmarkFinder(self._bt, estimate, self._objects))
        return self.finders[-1]

    def advance(self, estimate: int, subgoal: Subgoal) -> LandmarkFinder | None:
        """Dry-run from ``estimate`` to ``subgoal``; return a finder on its end (None: failed)."""
        reached = self._dry_run(estimate, subgoal)
        if reached is None:
            self.notes.append({"subgoal": [str(g) for g in subgoal], "action": "dry run failed"})
            return None
        self.dry_runs += 1
        return self.at(reached)


def _objects(goal: Sequence[Literal]) -> set[str]:
    return {arg for lit in goal for arg in lit.atom[1]}


def _step_subgoal(
    finder: LandmarkFinder, mask: int, base: Subgoal, notes: list[dict[str, Any]]
) -> Subgoal:
    """Return the kept goal literals plus the step's facts, minus the literals it undoes.

    A kept literal is left out (the next agenda subgoal asks for it again) when a step
    fact naming one of its objects seems to need it undone (``LandmarkFinder.undoes``: a
    block cannot be clear while another stands on it), or when the two look exclusive:
    same predicate and first argument, other arguments (a robot in two rooms): cheap, and
    it only ever drops a kept literal from an intermediate subgoal.
    """
    bt = finder.bt
    facts = [bt.atoms[b] for b in bits(mask)]
    shape = {(a[0], a[1][:1]): a for a in facts if a[1]}
    kept: list[Literal] = []
    for lit in base:
        bit = bt.ids.get(lit.atom)
        if lit.positive and bit is not None:
            other = shape.get((lit.atom[0], lit.atom[1][:1]))
            args = set(lit.atom[1])
            undone = any(args & set(bt.atoms[b][1]) and finder.undoes(b, bit) for b in bits(mask))
            if (other is not None and other != lit.atom) or undone:
                notes.append({"literal": str(lit), "action": "released"})
                continue
        elif not lit.positive and lit.atom in facts:
            notes.append({"literal": str(lit), "action": "released"})
            continue
        kept.append(lit)
    return tuple(kept) + tuple(Literal(a) for a in facts if Literal(a) not in kept)
