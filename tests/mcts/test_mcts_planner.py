"""MCTSPlanner end to end with a scripted model (the stage's logic; no result claims)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mcts.mcts_support import ScriptedModel, examples, generated, segment
from nsplan.errors import ConfigError
from nsplan.llm import LLMRequest, UsageLedger
from nsplan.mcts import MCTSPlanner, plan_prompt
from nsplan.model import Plan, Task, validate
from nsplan.planners import Budget, PlanResult, Status, make_planner


def plan_request() -> LLMRequest:
    """A one-sample request (for a call booked to a ledger before the planner's)."""
    return LLMRequest(prompt="earlier")


GOOD = "(unstack b2 b1)\n(put-down b2 p1)\n(pick-up b1 t1)"
BAD = "(unstack b2 b1)\n(pick-up b1 t1)"  # the hand is full: pick-up is inapplicable


@pytest.fixture(scope="module")
def sub() -> Task:
    """The first three witness steps of blocksworld-new n=2 as a sub-problem."""
    task, plan = generated("blocksworld-new", 2)
    return segment(task, plan, 0, 3)[0]


def _planner(model: ScriptedModel, **options: object) -> MCTSPlanner:
    return MCTSPlanner(model, examples=examples("blocksworld-new", 2), ns=3, **options)  # type: ignore[arg-type]


def test_solves_when_a_sample_reaches_the_subgoal(sub: Task) -> None:
    """A tree with a goal gives a validated plan, pure success, every stat reported."""
    model = ScriptedModel([[BAD, GOOD, "(unstack b2 b1)\n(put-down b2 p2)"]])
    result = _planner(model).solve(sub, Budget(30))
    assert result.solved and result.plan is not None
    assert validate(sub, result.plan).valid
    assert [str(s) for s in result.plan] == GOOD.split("\n")
    assert result.by_model is True and result.fallback is None
    assert result.stats["fallback_used"] == 0 and result.stats["samples"] == 3
    assert result.stats["llm_calls"] == 1 and result.stats["dropped_actions"] == 1
    assert result.details["constrain"] == "grammar" and result.details["weights"] == "logprob"
    assert result.details["tree"]["solution_depth"] == 3
    assert model.requests[0].n == 3 and model.requests[0].grammar is not None
    for key in (
        "tree_nodes",
        "tree_edges",
        "mcts_iterations",
        "resample_rounds",
        "prompt_tokens",
        "completion_tokens",
        "llm_time_s",
        "applicable_share",
    ):
        assert key in result.stats
    json.dumps(result.to_record())


def test_resamples_and_tells_the_model_what_was_inapplicable(sub: Task) -> None:
    """No goal in the first tree: a second round is sampled with feedback, then solved."""
    model = ScriptedModel([[BAD], [GOOD]])
    result = _planner(model, resample_rounds=1).solve(sub, Budget(30))
    assert result.solved and result.by_model is True
    assert result.stats["resample_rounds"] == 1 and result.stats["llm_calls"] == 2
    second = model.requests[1].messages[0].content
    assert "(pick-up b1 t1) was not applicable" in second
    assert "(pick-up b1 t1) was not applicable" not in model.requests[0].messages[0].content


def test_fails_cleanly_without_fallback(sub: Task) -> None:
    """No goal after every round and no fallback: an unsolved status, no plan."""
    model = ScriptedModel([[BAD]])
    result = _planner(model, resample_rounds=2, tell_inapplicable=False).solve(sub, Budget(30))
    assert result.status is Status.UNSOLVED_INCOMPLETE and result.plan is None
    assert result.stats["llm_calls"] == 3 and result.stats["mcts_iterations"] == 0
    assert result.by_model is False
    assert "was not applicable" not in model.requests[2].messages[0].content


def test_falls_back_to_the_symbolic_planner_and_says_so(sub: Task) -> None:
    """The fallback's validated plan is a success, but not a pure one."""
    model = ScriptedModel([["(stack b1 b2)"]])
    planner = _planner(model, resample_rounds=0, fallback=make_planner("bfs"))
    result = planner.solve(sub, Budget(30))
    assert result.solved and result.plan is not None and validate(sub, result.plan).valid
    assert result.by_model is False and result.fallback == "symbolic"
    assert result.stats["fallback_used"] == 1


class _LyingPlanner:
    """A fallback that claims success with an invalid plan."""

    name = "liar"

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        return PlanResult(Status.SOLVED_SATISFICING, plan=Plan.of(["(stack b1 b2)"]))


def test_an_invalid_plan_is_never_reported_as_success(sub: Task) -> None:
    """A fallback's invalid plan is caught by the validator and reported as an error."""
    planner = _planner(ScriptedModel([[BAD]]), resample_rounds=0, fallback=_LyingPlanner())
    result = planner.solve(sub, Budget(30))
    assert not result.solved and result.status is Status.ERROR
    assert "does not validate" in result.message


def test_subgoal_that_already_holds_costs_no_model_call(sub: Task) -> None:
    """The empty plan, and the model is not called."""
    model = ScriptedModel([[GOOD]])
    done = sub.with_problem(goal=sub.goal[:0])
    result = _planner(model).solve(done, Budget(30))
    assert result.solved and result.plan == Plan() and model.requests == []
    assert result.stats["samples"] == 0 and result.stats["fallback_used"] == 0
    assert set(result.stats) == set(_planner(model).solve(sub, Budget(30)).stats)


def test_no_applicable_action_is_unsolvable_without_a_model_call(sub: Task) -> None:
    """A state where nothing applies and the subgoal fails is proven unsolvable."""
    model = ScriptedModel([[GOOD]])
    stuck = sub.with_problem(init=frozenset())
    result = _planner(model).solve(stuck, Budget(30))
    assert result.status is Status.UNSOLVABLE and model.requests == []


def test_time_budget_spent_in_sampling_is_a_timeout_without_fallback(sub: Task) -> None:
    """When the model used up the time budget, no re-sampling and no fallback: TIMEOUT."""
    ticks = iter(range(0, 10**6, 50))  # every clock reading is 50 s later

    def clock() -> float:
        return float(next(ticks))

    fallback = _CountingPlanner()
    planner = _planner(ScriptedModel([[BAD]]), resample_rounds=3, fallback=fallback, clock=clock)
    result = planner.solve(sub, Budget(60))
    assert result.status is Status.TIMEOUT and result.plan is None
    assert result.stats["llm_calls"] == 1 and fallback.calls == 0


class _CountingPlanner:
    """A fallback that counts its calls and finds nothing."""

    name = "counting"

    def __init__(self) -> None:
        self.calls = 0

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        self.calls += 1
        return PlanResult(Status.UNSOLVED_INCOMPLETE)


def test_constrain_none_sends_no_grammar_and_ledger_books_calls(sub: Task) -> None:
    """constrain="none" asks without a grammar; the ledger books the sampling stage."""
    model = ScriptedModel([[GOOD]])
    ledger = UsageLedger()
    result = _planner(model, constrain="none", ledger=ledger).solve(sub, Budget(30))
    assert model.requests[0].grammar is None and result.details["constrain"] == "none"
    assert ledger.stage("mcts-sampling").calls == 1


def test_usage_is_read_from_the_ledger_of_this_solve(sub: Task) -> None:
    """The result's usage and llm stats are the ledger's delta: a shared ledger's earlier
    calls are not counted, and a planner given no ledger keeps its own."""
    ledger = UsageLedger()
    earlier = ledger.meter(ScriptedModel([[GOOD]]), "earlier")
    earlier.complete(plan_request())
    model = ScriptedModel([[BAD], [GOOD]])
    result = _planner(model, resample_rounds=1, ledger=ledger).solve(sub, Budget(30))
    usage = result.usage
    assert usage is not None and usage.calls == 2 == result.stats["llm_calls"]
    assert usage.prompt_tokens == 20 == result.stats["prompt_tokens"]
    assert usage.completion_tokens == 30 == result.stats["completion_tokens"]
    assert [name for name, _ in usage.stages] == ["mcts-sampling"]
    assert ledger.total().calls == 3  # the earlier call stays in the ledger, not the result
    own = _planner(ScriptedModel([[GOOD]])).solve(sub, Budget(30))
    assert own.usage is not None and own.usage.calls == 1 == own.stats["llm_calls"]
    record = json.loads(json.dumps(result.to_record()))
    assert record["usage"]["calls"] == 2 and record["fallback"] is None


def test_unsolved_result_names_its_stage_and_reason(sub: Task) -> None:
    """A result without a plan says where (planning) and why (its message), typed."""
    result = _planner(ScriptedModel([[BAD]])).solve(sub, Budget(30))
    assert result.failure_stage == "planning" and result.failure_reason == result.message
    solved = _planner(ScriptedModel([[GOOD]])).solve(sub, Budget(30))
    assert solved.failure_stage is None and solved.failure_reason is None


def test_grammar_first_restricts_the_first_line_to_applicable_actions(sub: Task) -> None:
    """constrain="grammar-first" sends the grammar whose first line applies in s_i."""
    model = ScriptedModel([[GOOD]])
    result = _planner(model, constrain="grammar-first").solve(sub, Budget(30))
    grammar = model.requests[0].grammar
    assert grammar is not None and 'first ::= "(" ("unstack b2 b1")' in grammar
    assert result.details["constrain"] == "grammar-first"


def test_tree_dir_gets_a_dot_picture_with_the_chosen_path(sub: Task, tmp_path: Path) -> None:
    """The tree is written as DOT (and SVG/PNG when dot exists), the path highlighted."""
    model = ScriptedModel([[GOOD, BAD]])
    result = _planner(model, tree_dir=tmp_path).solve(sub, Budget(30))
    dot = Path(result.details["tree_dot"])
    text = dot.read_text()
    assert text.startswith("digraph mcts {") and "(put-down b2 p1)" in text
    assert text.count('color="#cc0000", penwidth=2.5') == 3  # the three chosen edges
    for image in result.details["tree_images"]:
        assert Path(image).stat().st_size > 0


def test_prompt_holds_domain_examples_state_and_subgoal(sub: Task) -> None:
    """The prompt names every action schema, the examples' plans, s_i and the subgoal."""
    (message,) = plan_prompt(sub, examples("blocksworld-new", 2))
    text = message.content
    for name in sub.schemas:
        assert f"({name} " in text
    assert "Example 2" in text and "(on b2 b1)" in text
    assert all(str(g) in text for g in sub.goal)


@pytest.mark.parametrize(
    "options",
    [
        {"ns": 0},
        {"iterations": 0},
        {"constrain": "json"},
        {"temperature": -1.0},
        {"resample_rounds": -1},
    ],
)
def test_bad_options_are_config_errors(options: dict[str, object]) -> None:
    """Bad options raise ConfigError before anything runs."""
    with pytest.raises(ConfigError):
        MCTSPlanner(ScriptedModel([[GOOD]]), examples=(), **options)  # type: ignore[arg-type]
