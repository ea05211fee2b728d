"""MCTSPlanner with real models: the embedded SmolLM2 in-process, and llama.cpp's HTTP server.

The 135M model rarely samples a whole valid sub-plan, so these tests demand honesty, not
success: a plan reported as solved validates, pure and fallback success are told apart,
and a failure is a clean status.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from llm_server import LlamaServer
from mcts.mcts_support import examples, generated, segment
from nsplan.errors import LLMConfigError
from nsplan.llm import make_model
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model
from nsplan.mcts import MCTSPlanner
from nsplan.model import validate
from nsplan.planners import Budget, PlanResult, Status, make_planner

pytestmark = [pytest.mark.embedded, pytest.mark.slow]


@pytest.fixture(scope="module")
def model() -> Iterator[EmbeddedModel]:
    """The embedded model on one thread (two cores shared by many processes)."""
    m = EmbeddedModel(EmbeddedConfig(find_embedded_model(), n_ctx=2048, n_threads=1))
    yield m
    m.close()


def _check_honest(result: PlanResult, task: object) -> None:
    if result.solved:
        assert result.plan is not None and validate(task, result.plan).valid  # type: ignore[arg-type]
        assert result.by_model is (result.stats["fallback_used"] == 0)
    else:
        assert result.plan is None
        assert result.status in (Status.UNSOLVED_INCOMPLETE, Status.TIMEOUT)
        assert result.by_model is False


@pytest.mark.parametrize(
    ("domain", "fallback"),
    [("blocksworld-new", False), ("gripper-new", True), ("barman-new", False)],
)
def test_embedded_model_gives_a_valid_plan_or_a_clean_failure(
    model: EmbeddedModel, domain: str, fallback: bool
) -> None:
    """A 2-step sub-problem of each domain (n=2): a validated plan or a clean failure.

    With Fast Downward as fallback (gripper) the sub-problem is always solved, and the
    result says whether MCTS or the fallback solved it.
    """
    task, plan = generated(domain, 2)
    sub, _ = segment(task, plan, 0, 2)
    planner = MCTSPlanner(
        model,
        examples=examples(domain, 2, count=1, length=2),
        ns=2,
        max_tokens=24,
        resample_rounds=0,
        fallback=make_planner("fd", alias="lama-first") if fallback else None,
    )
    result = planner.solve(sub, Budget(120))
    _check_honest(result, sub)
    assert result.stats["samples"] == 2 and result.stats["llm_calls"] == 1
    assert result.details["constrain"] == "grammar" and result.details["weights"] == "logprob"
    tree = result.details["tree"]
    assert tree["nodes"] == result.stats["tree_nodes"] >= 1
    assert sum(tree["dropped_by_reason"].values()) == result.stats["dropped_actions"]
    if fallback:
        assert result.solved
        used = not result.by_model
        assert result.stats["fallback_used"] == int(used)
        assert result.fallback == ("symbolic" if used else None)


def test_plan_sampling_through_openai_against_a_real_llama_server(
    llama_server: LlamaServer,
) -> None:
    """n samples with log-probabilities over real HTTP; the grammar holds when it is sent."""
    grammar_supported = True
    try:
        remote = make_model(llama_server.spec)
    except LLMConfigError:  # an openai backend that does not know the grammar option yet
        remote = make_model(llama_server.spec.replace("&grammar=llama", ""))
        grammar_supported = False
    task, plan = generated("blocksworld-new", 2)
    sub, _ = segment(task, plan, 0, 2)
    planner = MCTSPlanner(
        remote,
        examples=examples("blocksworld-new", 2, count=1, length=2),
        ns=2,
        max_tokens=24,
        resample_rounds=0,
    )
    result = planner.solve(sub, Budget(120))
    _check_honest(result, sub)
    assert result.stats["samples"] == 2
    assert result.details["weights"] == "logprob"
    texts = result.details["rounds"][0]["texts"]
    assert len(texts) == 2
    if grammar_supported:
        assert result.details["constrain"] == "grammar"
        names = {" ".join((a.name, *a.args)) for a in sub.ground_all()}
        for text in texts:
            for line in text.split("\n")[:-1]:
                assert line[1:-1] in names
    remote.close()
