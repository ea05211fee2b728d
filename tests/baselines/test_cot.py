"""The CoT baseline with a scripted model: success only for a valid plan, failures explained."""

from __future__ import annotations

import json

import pytest

from nsplan.baselines import CoTPlanner, load_cot_examples
from nsplan.baselines.cot import cot_plan_grammar, parse_answer
from nsplan.domains import DOMAINS, get_domain
from nsplan.model import Plan, validate
from nsplan.pddl import parse_task
from nsplan.planners import Budget, Planner, Status
from nsplan.prompts import example_text
from pipeline.formul_fake import ScriptedModel


def _task(domain: str = "blocksworld-new", n: int = 3):  # type: ignore[no-untyped-def]
    d = get_domain(domain)
    p = d.generate(n=n, seed=0, index=0)
    return d, p, parse_task(d.domain_pddl, p.problem_pddl)


def test_valid_plan_is_solved() -> None:
    """A reasoning followed by a valid plan (the generator's witness) is SOLVED, and the
    prompt carries the domain, two worked examples and the problem."""
    d, p, task = _task()
    plan = "\n".join(d.witness_plan(p))
    model = ScriptedModel([f"First I clear the blocks.\nPlan:\n{plan}\n"])
    planner = CoTPlanner(model)
    assert isinstance(planner, Planner)
    result = planner.solve(task, Budget(time_s=30))
    assert result.status is Status.SOLVED_SATISFICING and result.plan is not None
    assert validate(task, result.plan).valid
    prompt = model.requests[0].messages[-1].content
    assert prompt.count("Example problem:") == 2 and task.problem_pddl().strip() in prompt
    assert result.stats["llm_calls"] == 1 and result.details["constrained"]
    assert result.usage is not None and result.usage.calls == 1
    assert result.failure_stage is None and result.fallback is None and result.by_model
    assert len(result.details["examples_used"]) == 2
    json.dumps(result.to_record())


def test_invalid_plan_names_its_first_bad_step() -> None:
    """A plan whose second step is inapplicable fails with that step's index and reason."""
    _, _, task = _task()
    first = next(a for a in task.ground_all() if a.applicable(task.init))
    answer = f"Plan:\n({first.name} {' '.join(first.args)})\n({first.name} {' '.join(first.args)})"
    result = CoTPlanner(ScriptedModel([answer])).solve(task, Budget(time_s=30))
    assert result.status is Status.UNSOLVED_INCOMPLETE and result.plan is None
    assert result.details["first_invalid_step"] == 1
    assert "step 2" in result.details["failure_reason"]
    assert result.failure_stage == "planning"
    assert result.failure_reason == result.details["failure_reason"]
    assert len(result.details["parsed_actions"]) == 2


@pytest.mark.parametrize(
    ("answer", "reason"),
    [
        ("", "empty answer"),
        ("I would move the blocks.", "no action line"),
        ("Plan:\n(fly b1)", "unknown"),
    ],
)
def test_unusable_answers_fail_cleanly(answer: str, reason: str) -> None:
    """Empty answers, prose and invented actions are failures with a reason, not errors."""
    _, _, task = _task()
    result = CoTPlanner(ScriptedModel([answer]), n_examples=0).solve(task, Budget(time_s=30))
    assert result.status is Status.UNSOLVED_INCOMPLETE
    assert reason in result.details["failure_reason"]
    assert result.details["raw_answer"] == answer


def test_context_overflow_drops_examples() -> None:
    """When the prompt overflows, the planner retries with one example fewer (recorded)."""
    _, p, task = _task("gripper-new", n=2)
    d = get_domain("gripper-new")
    plan = "\n".join(d.witness_plan(p))
    model = ScriptedModel([f"Plan:\n{plan}"], overflow_calls=[0])
    result = CoTPlanner(model, n_examples=2).solve(task, Budget(time_s=30))
    assert result.solved and len(result.details["examples_used"]) == 1
    assert result.stats["llm_calls"] == 2
    # Read from the ledger: one answered call, one that overflowed (booked as an error).
    assert result.usage is not None and (result.usage.calls, result.usage.errors) == (1, 1)


def test_unconstrained_sends_no_grammar() -> None:
    """constrain=False sends no grammar; constrain=True sends the typed plan grammar."""
    _, _, task = _task()
    plain = ScriptedModel(["Plan:\n"])
    CoTPlanner(plain, constrain=False).solve(task, Budget(time_s=30))
    assert plain.requests[0].grammar is None
    grammar = cot_plan_grammar(task)
    assert '"Plan:' in grammar and all(
        f'"{a}' in grammar or f'"({a}' in grammar for a in task.schemas
    )


def test_parse_answer_reads_after_the_last_plan_mark() -> None:
    """Actions mentioned in the reasoning are ignored once a Plan: block follows."""
    steps = parse_answer("I could (stack a b).\nPlan:\n1. (pick-up a)\n(stack a b) ; done\n")
    assert [str(s) for s in steps] == ["(pick-up a)", "(stack a b)"]


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_shipped_examples_are_valid(name: str) -> None:
    """Every shipped CoT example's plan is valid for its problem, the reasoning is about that
    plan, and the shipped formulation example is the generator's problem it names."""
    dom = get_domain(name)
    examples = load_cot_examples(name)
    assert len(examples) == 3
    for ex in examples:
        task = parse_task(dom.domain_pddl, ex.problem_pddl)
        assert validate(task, Plan.of(ex.plan)).valid
        assert all(step in ex.reasoning for step in ex.plan)
    text = example_text(name, "formulation.json")
    assert text is not None, f"no shipped formulation example for {name}"
    form = json.loads(text)
    n = 1 if "barman" in name else max(dom.min_n, 2)
    truth = dom.generate(n=n, seed=99, index=0)
    shown = parse_task(dom.domain_pddl, form["problem_pddl"])
    true_task = parse_task(dom.domain_pddl, truth.problem_pddl)
    assert shown.problem_pddl() == form["problem_pddl"]  # in the writer's (grammar's) layout
    assert (shown.objects, shown.init, shown.goal) == (
        true_task.objects,
        true_task.init,
        true_task.goal,
    )
    assert form["scene"] == truth.scene_text and form["goal"] == truth.goal_text
