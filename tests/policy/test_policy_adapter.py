"""The shipped LoRA policy: it is in every record, gets its prompt, changes the model, and helps.

Reading the adapter (its manifest, identity and plan prompt) is tested in tests/llm.
"""

from __future__ import annotations

import pytest

from nsplan.bench.config import BenchConfig, parse_methods
from nsplan.llm import (
    LLMRequest,
    ModelIdentity,
    load_adapter,
    make_model,
    shipped_adapter_dir,
)
from nsplan.llm.spec import adapter_identity
from nsplan.mcts import MCTSPlanner
from nsplan.model import content_hash, problem_hash
from nsplan.planners import Budget
from nsplan.policy.data import POLICY_PROMPT, load_generated, subproblems
from nsplan.policy.heldout import shipped_training_hashes, shipped_training_subproblem_hashes

_EMBEDDED = [pytest.mark.embedded, pytest.mark.slow]


def test_the_shipped_adapter_was_trained_on_the_policy_prompt() -> None:
    """The trainer's prompt name is the one the shipped manifest gives the model layer."""
    info = load_adapter(shipped_adapter_dir())
    assert info.prompt == POLICY_PROMPT
    assert make_model("embedded").identity.plan_prompt == POLICY_PROMPT


def test_bench_records_name_the_adapter() -> None:
    """A model method's items name the adapter the spec loads (a method that asks no model
    names none: see tests/bench/test_honest_eval.py)."""
    methods = parse_methods("symbolic")  # the LLM decomposer asks the model
    tuned = BenchConfig(("gripper-new",), (2,), 1, methods, llm="embedded")
    base = BenchConfig(("gripper-new",), (2,), 1, methods, llm="embedded?adapter=none")
    assert tuned.items()[0].llm_adapter == adapter_identity("embedded") is not None
    assert base.items()[0].llm_adapter is None
    assert tuned.config_hash != base.config_hash  # a retrained policy is another model
    assert adapter_identity("openai:gpt-4o") is None


class _PolicyIdentity:
    """A scripted model whose identity says it wants the policy prompt (stage logic only)."""

    def __init__(self, inner: object, prompt: str) -> None:
        self._inner = inner
        self._prompt = prompt

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "scripted", plan_prompt=self._prompt)

    def __getattr__(self, name: str) -> object:
        return getattr(self._inner, name)


def test_mcts_planner_samples_the_policy_with_its_own_prompt() -> None:
    from mcts.mcts_support import ScriptedModel

    task = load_generated("gripper-new", 2, 0, 0)
    sub, plan = subproblems(task, Budget(time_s=30))[0]
    scripted = ScriptedModel([["\n".join(str(s) for s in plan.steps)]])
    model = _PolicyIdentity(scripted, POLICY_PROMPT)
    result = MCTSPlanner(model, examples=(), fallback=None, ns=2).solve(  # type: ignore[arg-type]
        sub, Budget(time_s=30)
    )
    assert result.status.solved and result.by_model
    assert result.details["prompt"] == POLICY_PROMPT
    sent = scripted.requests[0]
    assert sent.messages[0].content.startswith("Write a plan, one action per line.")
    assert sent.max_tokens == 512
    plain = MCTSPlanner(scripted, examples=(), fallback=None, ns=2)  # type: ignore[arg-type]
    assert plain.solve(sub, Budget(time_s=30)).details["prompt"] == "plan_v1"


@pytest.mark.parametrize("spec", ["embedded?threads=1"])
@pytest.mark.embedded
def test_adapter_changes_the_models_log_probabilities(spec: str) -> None:
    task = load_generated("blocksworld-new", 2, 0, 0)
    sub, _ = subproblems(task, Budget(time_s=30))[0]
    from nsplan.mcts.sampling import plan_prompt

    request = LLMRequest(
        messages=plan_prompt(sub, (), version=POLICY_PROMPT), max_tokens=12, temperature=0.0
    )
    tuned = make_model(spec).complete(request).samples[0]
    base = make_model(spec + "&adapter=none").complete(request).samples[0]
    assert tuned.tokens and base.tokens
    if tuned.text == base.text:
        assert [t.logprob for t in tuned.tokens] != [t.logprob for t in base.tokens]
    # The tuned policy writes an action of the domain from its first token on.
    assert tuned.text.lstrip().startswith("(")


def _applicable(spec: str, subs: list[tuple[object, object]], examples: bool) -> tuple[int, int]:
    from nsplan.mcts import planning_examples

    model = make_model(spec)
    accepted = checked = 0
    for sub, _ in subs:
        shots = planning_examples(sub, 3, 0) if examples else ()  # type: ignore[arg-type]
        planner = MCTSPlanner(model, examples=shots, ns=3, resample_rounds=0, fallback=None)
        result = planner.solve(sub, Budget(time_s=120))  # type: ignore[arg-type]
        n = int(result.stats["checked_actions"])
        checked += n
        accepted += round(float(result.stats["applicable_share"]) * n)
    model.close()
    return accepted, checked


@pytest.mark.slow
@pytest.mark.embedded
def test_tuned_policy_samples_more_applicable_actions_than_the_base_model() -> None:
    """Sub-problems the shipped adapter was not trained on (by content), the grammar for both."""
    task = load_generated("blocksworld-new", 3, 0, 1)
    assert problem_hash(task) not in shipped_training_hashes()
    trained = shipped_training_subproblem_hashes("blocksworld-new", 3)
    subs = [
        (sub, plan)
        for sub, plan in subproblems(task, Budget(time_s=30))
        if content_hash(sub.domain_name, sub.init, sub.goal) not in trained
    ][:2]
    assert subs
    tuned = _applicable("embedded?threads=1", subs, examples=False)
    base = _applicable("embedded?threads=1&adapter=none", subs, examples=True)
    assert tuned[1] > 0
    assert tuned[0] / tuned[1] > (base[0] / base[1] if base[1] else 0.0)
