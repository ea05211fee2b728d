"""The LLM decomposer with a scripted model (malformed answers included) and the real one."""

from __future__ import annotations

import pytest

from nsplan.decomposition import DecompositionExample, LLMDecomposer
from nsplan.grammars.literals import literal_list_grammar
from nsplan.llm import UsageLedger
from nsplan.model import validate
from nsplan.pipeline import NeuroSymbolicPlanner
from nsplan.planners import Budget
from nsplan.planners.search import WeightedAStar
from pipeline_support import ScriptedModel, generated


def _run(answers: list[str], **kw: object):  # type: ignore[no-untyped-def]
    task = generated("blocksworld-new", 4)
    model = ScriptedModel(answers)
    ledger = UsageLedger()
    dec = LLMDecomposer(model, ledger=ledger, **kw)  # type: ignore[arg-type]
    planner = NeuroSymbolicPlanner(dec, WeightedAStar(weight=float("inf")), ledger=ledger)
    return task, model, planner.solve(task, Budget(time_s=30))


def test_good_answer_becomes_subgoals_ending_with_goal() -> None:
    """Literals the task knows become subgoals; the last subgoal is the goal."""
    task = generated("blocksworld-new", 4)
    goal_lits = " ".join(str(g) for g in task.goal)
    task, model, result = _run([f"1. {task.goal[0]}\n2. {goal_lits}\n"])
    assert result.plan is not None and validate(task, result.plan).valid
    dec = result.details["trace"]["decompositions"][0]
    assert dec["ok"] and dec["subgoals"][-1] == [str(g) for g in task.goal]
    assert result.stats["llm_calls"] == 1 and result.stats["prompt_tokens"] == 10
    assert model.requests[0].grammar is not None
    call = dec["calls"][0]
    assert call["messages"][0]["content"] == model.requests[0].messages[0].content


@pytest.mark.parametrize(
    "answer",
    [
        "",
        "1. (on b1",
        "1. (on bx b99) (floating b1)\n2. (on-table b1 t9)",
        "I think you should stack.",
        "1. (((",
    ],
)
def test_bad_answers_never_crash_and_fall_back_recorded(answer: str) -> None:
    """Empty, truncated, invented-object or prose answers are re-asked, then the goal is used."""
    task, model, result = _run([answer], reask=1)
    assert len(model.requests) == 2  # asked once more
    dec = result.details["trace"]["decompositions"][0]
    assert dec["ok"] is False
    assert result.details["fallback"] is not None and "undivided goal" in result.details["fallback"]
    assert any(n.get("action") == "fallback" for n in dec["notes"])
    if result.plan is not None:
        assert validate(task, result.plan).valid


def test_invented_objects_are_dropped_and_noted() -> None:
    """Unknown objects and predicates are dropped one literal at a time, with the reason."""
    task = generated("blocksworld-new", 4)
    answer = f"1. (on b1 b77) {task.goal[0]}\n2. (fly b1)\n"
    task, _, result = _run([answer])
    notes = result.details["trace"]["decompositions"][0]["notes"]
    reasons = " ".join(n.get("reason", "") for n in notes)
    assert "unknown object 'b77'" in reasons and "unknown predicate 'fly'" in reasons
    assert result.plan is not None and validate(task, result.plan).valid


def test_unconstrained_request_has_no_grammar() -> None:
    """With constrain=False the request carries no grammar (the ablation)."""
    _, model, _ = _run(["1. (clear b1)"], constrain=False)
    assert model.requests[0].grammar is None


def test_literal_grammar_is_deterministic_and_skips_static_predicates() -> None:
    """The grammar names only predicates actions change, the same text every time."""
    task = generated("gripper-new", 3)
    text = literal_list_grammar(task)
    assert text == literal_list_grammar(task)
    assert "has-gripper" not in text and '"(at-robot"' in text


@pytest.mark.embedded
@pytest.mark.slow
def test_embedded_model_decomposition_runs_and_reports_honestly() -> None:
    """The real 135M model, constrained: the run ends in a validated plan or a named failure."""
    from nsplan.llm import make_model

    task = generated("blocksworld-new", 3)
    model = make_model("embedded")
    try:
        ledger = UsageLedger()
        # A short one-shot example keeps the prompt (and the test's time) small.
        example = DecompositionExample(
            problem_pddl="(define (problem ex) (:domain blocksworld-new) ...)",
            plan=("(unstack b2 b1)", "(put-down b2 p1)"),
            explanation="To reach (clear b1): (unstack b2 b1); then (put-down b2 p1).",
            subgoals=(("(clear b1)",),),
            source="test",
        )
        dec = LLMDecomposer(model, example=example, max_tokens=24, reask=0, ledger=ledger)
        planner = NeuroSymbolicPlanner(dec, WeightedAStar(weight=float("inf")), ledger=ledger)
        result = planner.solve(task, Budget(time_s=120))
    finally:
        model.close()
    assert result.stats["llm_calls"] == 1
    call = result.details["trace"]["decompositions"][0]["calls"][0]
    assert isinstance(call["answer"], str)
    if result.plan is not None:
        assert validate(task, result.plan).valid
    else:
        assert result.details["failure_stage"] in ("decomposition", "planning", "validation")


def test_jointly_impossible_subgoal_is_skipped_and_recorded() -> None:
    """Literals reachable alone but not together ((holding b1) (hand-empty)) are skipped."""
    task, _, result = _run(["1. (holding b1) (hand-empty)\n"])
    assert result.plan is not None and validate(task, result.plan).valid
    first = result.details["trace"]["subgoals"][0]
    assert first["action"] == "skipped" and "unreachable" in first["reason"]
