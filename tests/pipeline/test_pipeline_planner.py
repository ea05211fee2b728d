"""The subgoal loop end to end: agenda decomposition, sub-plans, re-decomposition, validation."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.decomposition import AgendaDecomposer, NoDecomposer
from nsplan.llm import UsageLedger
from nsplan.model import validate
from nsplan.pddl import load_task
from nsplan.pipeline import STATS_KEYS, NeuroSymbolicPlanner, make_method
from nsplan.planners import Budget, PlanResult, SolvedBy, Status
from nsplan.planners.search import WeightedAStar
from pipeline_support import generated

IPC = Path(__file__).parent.parent / "data" / "ipc"


@pytest.mark.parametrize(
    "domain,n", [("blocksworld-new", 10), ("gripper-new", 10), ("barman-new", 10)]
)
def test_symbolic_agenda_solves_generated_problems(domain: str, n: int) -> None:
    """symbolic:decomposer=agenda returns a plan the validator accepts, with the contract keys."""
    task = generated(domain, n)
    result = make_method("symbolic:decomposer=agenda").solve(task, Budget(time_s=120))
    assert result.plan is not None, result.failure_reason
    assert validate(task, result.plan).valid
    assert set(STATS_KEYS) <= set(result.stats)
    assert result.failure_stage is None and result.details["failure_stage"] is None
    by = result.solved_by
    assert by is not None and 1 <= by.symbolic <= result.stats["subgoals"]
    assert by == SolvedBy(symbolic=by.symbolic)  # skipped subgoals (already true) count in none
    assert result.fallback is None and not result.by_model
    trace = result.details["trace"]
    assert trace["verdict"]["success"] and trace["validation"]["valid"]
    assert trace["verdict"]["plan_length"] == len(result.plan)


@pytest.mark.parametrize(
    "problem", ["probBLOCKS-4-0.pddl", "probBLOCKS-4-1.pddl", "probBLOCKS-5-0.pddl"]
)
def test_symbolic_agenda_solves_ipc_blocksworld(problem: str) -> None:
    """Real IPC blocksworld problems are solved with validated plans."""
    task = load_task(IPC / "blocksworld" / "domain.pddl", IPC / "blocksworld" / problem)
    result = make_method("symbolic:decomposer=agenda").solve(task, Budget(time_s=60))
    assert result.plan is not None and validate(task, result.plan).valid


def test_too_small_budget_triggers_redecomposition() -> None:
    """A sub-problem over its state budget is decomposed again and then solved."""
    task = generated("blocksworld-new", 5)
    # The undivided search needs about 100 states here (boosted greedy search).
    tight = WeightedAStar(weight=float("inf"), max_states=50)
    whole = NeuroSymbolicPlanner(NoDecomposer(), tight, max_depth=0).solve(task, Budget(60))
    assert whole.plan is None and whole.failure_stage == "planning"
    planner = NeuroSymbolicPlanner(
        NoDecomposer(), tight, max_depth=2, redecomposer=AgendaDecomposer()
    )
    result = planner.solve(task, Budget(time_s=60))
    assert result.stats["redecompositions"] >= 1
    assert result.plan is not None and validate(task, result.plan).valid
    depths = {r["depth"] for r in result.details["trace"]["subgoals"]}
    assert 1 in depths


def test_unsolvable_goal_fails_in_planning_stage_and_names_subgoal() -> None:
    """A goal no plan reaches is a clean failure of the planning stage, naming the subgoal."""
    task = generated("blocksworld-new", 3)
    from nsplan.model import Literal

    bad = task.with_problem(goal=(Literal(("holding", ("b1",))), Literal(("hand-empty", ()))))
    result = make_method("symbolic:decomposer=agenda").solve(bad, Budget(time_s=20))
    assert result.plan is None and result.status is not Status.SOLVED_SATISFICING
    assert result.failure_stage == "planning" == result.details["failure_stage"]
    assert result.failure_reason is not None and "subgoal" in result.failure_reason
    assert result.failure_reason == result.details["failure_reason"]


@pytest.mark.parametrize(
    "spec", ["fd:alias=lama-first", "symbolic:decomposer=agenda", "symbolic:decomposer=none"]
)
def test_a_goal_proven_unreachable_from_the_initial_state_is_unsolvable(spec: str) -> None:
    """Fast Downward's or the search's proof about the undivided goal (or a part of it) from
    the initial state is a proof about the task: it was reported unsolved-incomplete, so
    unified-planning heard UNSOLVABLE_INCOMPLETELY for a proven task."""
    from nsplan.model import Literal

    task = generated("blocksworld-new", 3)
    bad = task.with_problem(goal=(Literal(("holding", ("b1",))), Literal(("hand-empty", ()))))
    result = make_method(spec).solve(bad, Budget(time_s=30))
    assert result.plan is None and result.status is Status.UNSOLVABLE, result.message


def test_action_elimination_never_lengthens_and_keeps_validity() -> None:
    """Removing redundant steps keeps the plan valid and never makes it longer."""
    from nsplan.pipeline import eliminate_actions

    task = generated("blocksworld-new", 4)
    plan = make_method("fd:alias=lama-first").solve(task, Budget(60)).plan
    assert plan is not None
    short = eliminate_actions(task, plan)
    assert len(short) <= len(plan) and validate(task, short).valid


class _DeadEndAfterFirst:
    """Solves with the real search, but calls every sub-problem not starting at init a dead end."""

    name = "dead-end"

    def __init__(self, init: frozenset) -> None:  # type: ignore[type-arg]
        self._init = init
        self._search = WeightedAStar(weight=float("inf"))

    def solve(self, task, budget):  # type: ignore[no-untyped-def]
        if task.init != self._init:
            return PlanResult(Status.UNSOLVABLE, planner=self.name, message="dead end (scripted)")
        return self._search.solve(task, budget)


class _TwoSteps:
    name = "two-steps"

    def decompose(self, task, state, goal, budget):  # type: ignore[no-untyped-def]
        from nsplan.decomposition import Decomposition

        return Decomposition(((goal[0],), tuple(goal)), {"decomposer": self.name})


def test_dead_end_after_a_subplan_backtracks_and_merges() -> None:
    """A subgoal unreachable from the state a sub-plan left undoes that sub-plan and merges."""
    task = generated("blocksworld-new", 4)
    planner = NeuroSymbolicPlanner(_TwoSteps(), _DeadEndAfterFirst(task.init), max_depth=0)
    result = planner.solve(task, Budget(time_s=30))
    assert result.plan is not None and validate(task, result.plan).valid
    assert result.stats["backtracks"] == 1
    actions = [r.get("action") for r in result.details["trace"]["subgoals"]]
    assert "backtracked" in actions
    no_backtrack = NeuroSymbolicPlanner(
        _TwoSteps(), _DeadEndAfterFirst(task.init), max_depth=0, backtracks=0
    ).solve(task, Budget(time_s=30))
    assert no_backtrack.plan is None and no_backtrack.failure_stage == "planning"
    # A dead end after a sub-plan says nothing about the task: no proof, not UNSOLVABLE.
    assert no_backtrack.status is Status.UNSOLVED_INCOMPLETE


def test_auto_hands_large_subproblems_to_fast_downward() -> None:
    """A sub-problem the capped probe cannot solve goes to the next planner (here FD)."""
    from nsplan.pipeline import AutoPlanner
    from nsplan.planners import make_planner

    task = generated("blocksworld-new", 5)
    tiny = AutoPlanner([make_planner("fd", alias="lama-first")], probe_states=2)
    result = tiny.solve(task, Budget(time_s=60))
    assert result.plan is not None and validate(task, result.plan).valid
    assert result.details["chosen"] == "fd" and result.details["probe"]["status"] == "out-of-memory"
    roomy = AutoPlanner([make_planner("fd", alias="lama-first")]).solve(task, Budget(time_s=60))
    assert roomy.details["chosen"] == "wastar"


class _ModelPlanner:
    """Solves with the real search but says the model wrote the plan; books one model call."""

    name = "model-ish"

    def __init__(self, ledger: UsageLedger, fallback: bool = False) -> None:
        from mcts.mcts_support import ScriptedModel

        self._model = ledger.meter(ScriptedModel([["(noop)"]]), "sampling")
        self._search = WeightedAStar(weight=float("inf"))
        self._fallback = fallback

    def solve(self, task, budget):  # type: ignore[no-untyped-def]
        from dataclasses import replace

        from nsplan.llm import LLMRequest

        self._model.complete(LLMRequest(prompt="plan", n=2))
        found = self._search.solve(task, budget)
        if self._fallback:
            return replace(found, fallback="symbolic")
        return replace(found, by_model=found.plan is not None)


def test_typed_fields_say_who_solved_and_what_the_ledger_booked() -> None:
    """A run whose sub-plans all came from the model is pure, its usage is the ledger's delta
    (earlier calls on a shared ledger left out); a subgoal planner that fell back makes the
    run assisted and names the fallback."""
    task = generated("blocksworld-new", 3)
    ledger = UsageLedger()
    earlier = _ModelPlanner(ledger)
    earlier.solve(task, Budget(10))  # a call booked before the run
    pure = NeuroSymbolicPlanner(AgendaDecomposer(), _ModelPlanner(ledger), ledger=ledger)
    result = pure.solve(task, Budget(time_s=30))
    assert result.solved and result.by_model and result.fallback is None
    assert result.solved_by is not None
    n = result.solved_by.model  # one model call per sub-problem planned
    assert n >= 1 and result.solved_by == SolvedBy(model=n)
    assert result.usage is not None and result.usage.calls == n == result.stats["llm_calls"]
    assert result.usage.samples == 2 * n and ledger.total().calls == n + 1
    assert result.details["solved_by"] == result.solved_by.to_record()
    helped = NeuroSymbolicPlanner(AgendaDecomposer(), _ModelPlanner(ledger, fallback=True))
    assisted = helped.solve(task, Budget(time_s=30))
    assert assisted.solved and not assisted.by_model and assisted.usage is None
    assert assisted.fallback is not None and ": symbolic" in assisted.fallback
    assert assisted.solved_by is not None and assisted.solved_by.fallback == n


def test_a_subgoal_out_of_time_is_a_timeout_with_its_stage() -> None:
    """A sub-problem whose planner runs out of time fails the run as a TIMEOUT, in planning."""

    class _Slow:
        name = "slow"

        def solve(self, task, budget):  # type: ignore[no-untyped-def]
            return PlanResult(Status.TIMEOUT, planner=self.name, message="time limit reached")

    task = generated("blocksworld-new", 3)
    result = NeuroSymbolicPlanner(NoDecomposer(), _Slow(), max_depth=0).solve(task, Budget(30))
    assert result.status is Status.TIMEOUT and result.failure_stage == "planning"
    assert result.message == f"planning: {result.failure_reason}"
    unsolved = NeuroSymbolicPlanner(NoDecomposer(), _DeadEndAfterFirst(frozenset()), max_depth=0)
    dead = unsolved.solve(task, Budget(30))
    # Its word that the undivided goal is unreachable from the initial state is a proof.
    assert dead.status is Status.UNSOLVABLE and dead.failure_stage == "planning"


def test_auto_passes_the_chosen_planners_typed_fields_on() -> None:
    """What auto returns from its chain keeps that planner's fallback, usage and failure."""
    from nsplan.pipeline import AutoPlanner
    from nsplan.planners import ModelUsage

    class _Chained:
        name = "chained"

        def solve(self, task, budget):  # type: ignore[no-untyped-def]
            return PlanResult(
                Status.UNSOLVED_INCOMPLETE,
                message="no plan in the sampled tree",
                fallback="symbolic",
                usage=ModelUsage(calls=1),
            )

    task = generated("blocksworld-new", 5)
    result = AutoPlanner([_Chained()], probe_states=2).solve(task, Budget(time_s=30))
    assert result.planner == "auto" and result.details["chosen"] == "chained"
    assert result.fallback == "symbolic" and result.usage == ModelUsage(calls=1)
    assert (result.failure_stage, result.failure_reason) == (
        "planning",
        "no plan in the sampled tree",
    )
