"""Formulation and CoT with the real embedded SmolLM2 model: few tokens, small problems.

These check what a scripted model cannot: that llama.cpp accepts the grammars we build and
that the model's constrained output follows them. They do not expect the 135M model to
formulate or plan correctly (it does not; see docs/readme/formul.md for the measured rates).
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from nsplan.baselines import CoTPlanner
from nsplan.domains import get_domain
from nsplan.formulation import formulate
from nsplan.formulation.examples import formulation_example
from nsplan.grammars import candidate_objects, domain_signature, problem_grammar
from nsplan.llm import ChatMessage, LLMRequest
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model
from nsplan.pddl import parse_task
from nsplan.planners import Budget

pytestmark = [pytest.mark.embedded, pytest.mark.slow]


@pytest.fixture(scope="module")
def model() -> Iterator[EmbeddedModel]:
    """The embedded model, loaded once for this module."""
    m = EmbeddedModel(EmbeddedConfig(find_embedded_model(), n_ctx=4096, backend="embedded"))
    yield m
    m.close()


@pytest.mark.parametrize("domain", ("blocksworld-new", "gripper-new", "barman-new"))
def test_llama_cpp_accepts_the_problem_grammar(model: EmbeddedModel, domain: str) -> None:
    """The problem grammar of each paper domain parses in llama.cpp and the sample follows it."""
    dom = get_domain(domain)
    p = dom.generate(n=2, seed=0, index=0)
    sig = domain_signature(dom.domain_pddl)
    ex = formulation_example(dom.domain_pddl)
    grammar = problem_grammar(sig, candidate_objects(p.scene_text, sig, dict(ex.objects)))
    request = LLMRequest(
        messages=(ChatMessage("user", "Write a PDDL problem."),),
        temperature=0.0,
        max_tokens=6,
        grammar=grammar,
    )
    text = model.complete(request).samples[0].text
    layout = f"(define (problem NAME)\n  (:domain {sig.name})\n  (:objects\n    "
    # The sample is a prefix of the layout, up to the free problem name.
    assert text and (layout.startswith(text) or text.startswith("(define (problem ")), text
    if "\n" in text:
        rest = text.split("\n", 1)[1]
        assert layout.split("\n", 1)[1].startswith(rest), text


def test_llama_cpp_accepts_the_cot_grammar(model: EmbeddedModel) -> None:
    """The CoT grammar parses in llama.cpp; without room to think the answer is a plan."""
    dom = get_domain("blocksworld")
    p = dom.generate(n=2, seed=0, index=0)
    task = parse_task(dom.domain_pddl, p.problem_pddl)
    planner = CoTPlanner(model, n_examples=0, max_tokens=12, think_lines=0)
    result = planner.solve(task, Budget(time_s=120))
    assert result.details["constrained"]
    assert result.details["raw_answer"].startswith("Plan:\n(")
    assert result.details["parsed_actions"], result.details["raw_answer"]
    assert result.stats["completion_tokens"] <= 12


def test_embedded_formulation_fails_cleanly(model: EmbeddedModel) -> None:
    """With too few tokens the embedded model's problem is cut short: the stage reports a
    truncated answer (ok=False), having sent the grammar, and raises nothing."""
    dom = get_domain("blocksworld-new")
    p = dom.generate(n=2, seed=0, index=0)
    result = formulate(
        dom.domain_pddl, p.scene_text, p.goal_text, model, repair_rounds=0, max_tokens=16
    )
    assert not result.ok and result.grammar_used and result.rounds == 1
    assert "truncated" in result.errors[0]
    assert result.attempts[0].answer.startswith("(define (problem ")
