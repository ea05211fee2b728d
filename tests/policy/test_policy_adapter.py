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
from nsplan.policy.heldout import (
    adapter_training_hashes,
    shipped_training_hashes,
    shipped_training_subproblem_hashes,
)

_EMBEDDED = [pytest.mark.embedded, pytest.mark.slow]


def test_each_shipped_adapter_gets_the_prompt_it_was_trained_on() -> None:
    """The default (v2) and v1 by name: the manifest's prompt is what the model layer sends."""
    assert load_adapter(shipped_adapter_dir()).prompt == "plan_policy_v2"
    assert make_model("embedded").identity.plan_prompt == "plan_policy_v2"
    assert load_adapter(shipped_adapter_dir("smollm2-plan-v1")).prompt == POLICY_PROMPT
    assert make_model("embedded?adapter=smollm2-plan-v1").identity.plan_prompt == POLICY_PROMPT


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

    model = make_model(spec)
    version = model.identity.plan_prompt  # the shipped adapter's own prompt
    request = LLMRequest(
        messages=plan_prompt(sub, (), version=version), max_tokens=12, temperature=0.0
    )
    tuned = model.complete(request).samples[0]
    base = make_model(spec + "&adapter=none").complete(request).samples[0]
    assert tuned.tokens and base.tokens
    if tuned.text == base.text:
        assert [t.logprob for t in tuned.tokens] != [t.logprob for t in base.tokens]
    # The tuned policy writes an action of the domain from its first token on.
    assert tuned.text.lstrip().startswith("(")


def _pure(spec: str, task: object, subs: list[tuple[object, object]]) -> int:
    """Pure MCTS successes on ``subs``, as benchmarks/bench_policy.py runs them (sub level)."""
    from nsplan.mcts import planning_examples

    model = make_model(spec)
    solved = 0
    for sub, _ in subs:
        planner = MCTSPlanner(
            model,
            examples=planning_examples(task, 3, 0),  # type: ignore[arg-type]
            ns=5,
            max_tokens=64,  # a 1-2 step plan is about 25 tokens; a sample's prefix is the same
            constrain="grammar",
            resample_rounds=0,
            temperature=0.7,
            fallback=None,
            seed=0,
        )
        result = planner.solve(sub, Budget(time_s=120))  # type: ignore[arg-type]
        solved += int(result.by_model and result.status.solved)
    model.close()
    return solved


@pytest.mark.slow
@pytest.mark.embedded
def test_v2_solves_more_held_out_short_sub_problems_than_v1() -> None:
    """The first two landmark sub-problems (1-2 steps) of the first held-out Gripper-new n = 5
    problem: neither adapter was trained on the problem or on them (by content)."""
    task = load_generated("gripper-new", 5, 0, 0)
    v2 = adapter_training_hashes(shipped_adapter_dir("smollm2-plan-v2"))
    assert v2 is not None
    assert problem_hash(task) not in shipped_training_hashes() | v2[0] | v2[1]
    trained = shipped_training_subproblem_hashes("gripper-new", 5, jobs=2) | v2[1]
    subs = [
        (sub, plan)
        for sub, plan in subproblems(task, Budget(time_s=30), "landmarks")
        if content_hash(sub.domain_name, sub.init, sub.goal) not in trained
    ][:2]
    assert len(subs) == 2 and all(len(plan) <= 2 for _, plan in subs)
    v2_solved = _pure("embedded?adapter=smollm2-plan-v2&threads=1", task, subs)
    v1_solved = _pure("embedded?adapter=smollm2-plan-v1&threads=1", task, subs)
    assert v2_solved > v1_solved
