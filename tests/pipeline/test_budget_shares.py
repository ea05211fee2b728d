"""Budget shares (issue 19 item 3): a slow or dead model cannot spend the fallback's time.

With a symbolic fallback the model stages get a bounded share of the time limit (the
decomposition ``DECOMPOSITION_SHARE``, each MCTS sampling ``MODEL_SHARE`` of its sub-problem),
enforced by a Deadline on the model calls; without one (the paper's MCTS) the model may use
the whole budget and a decomposition that runs out of it fails the run. A model that could
not be reached is named in the result and the summary.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from llm.llm_stub import Behaviour, StubServer, free_port
from nsplan.cli.main import main
from nsplan.decomposition.base import Decomposition
from nsplan.domains import get_domain
from nsplan.errors import LLMConnectionError
from nsplan.llm import (
    Completion,
    FinishReason,
    LLMRequest,
    ModelIdentity,
    Sample,
    Usage,
    UsageLedger,
)
from nsplan.mcts.planner import MODEL_SHARE, MCTSPlanner
from nsplan.model import Literal, State, Task
from nsplan.pipeline.methods import make_method
from nsplan.pipeline.planner import DECOMPOSITION_SHARE, NeuroSymbolicPlanner
from nsplan.planners import Budget
from nsplan.planners.search import WeightedAStar
from pipeline_support import generated

# Imported before the runs: the openai SDK's first import takes seconds on a loaded machine
# (measured: 9 s at load 9), an uninterruptible start-up cost these tests do not measure.
pytest.importorskip("openai")

#: The slow model's stall: far longer than any time limit here, so only a deadline ends it.
STALL_S = 60.0


@pytest.fixture
def problem(tmp_path: Path) -> tuple[str, str]:
    """Blocksworld-new n = 3 (the issue's case) as files."""
    dom = get_domain("blocksworld-new")
    d, p = tmp_path / "domain.pddl", tmp_path / "p.pddl"
    d.write_text(dom.domain_pddl)
    p.write_text(dom.generate(3, 11, 0).problem_pddl)
    return str(d), str(p)


@pytest.fixture
def api_key(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test")
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")
    for name in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "NSPLAN_CACHE"):
        monkeypatch.delenv(name, raising=False)


@pytest.fixture
def slow_server() -> Iterator[StubServer]:
    """An OpenAI-compatible server that stalls every generation far beyond the limit."""
    with StubServer(Behaviour(delay_s=STALL_S, reply="(pick-up b1 t1)")) as server:
        yield server


def _plan(argv: Sequence[str]) -> tuple[int, str, float]:
    out, err = io.StringIO(), io.StringIO()
    start = time.monotonic()
    code = main(["plan", *argv], out=out, err=err)
    return code, out.getvalue() + err.getvalue(), time.monotonic() - start


@pytest.mark.slow
def test_slow_model_leaves_the_symbolic_fallback_its_time(
    problem: tuple[str, str], slow_server: StubServer, api_key: None, tmp_path: Path
) -> None:
    """A model that never answers in time uses its shares; the fallback still plans within
    the limit: exit 0, wall time below the limit, the split in the trace."""
    trace = tmp_path / "t.json"
    spec = f"openai:stub-model?base_url={slow_server.url}&retries=0"
    argv = [*problem, "--method", "mcts", "--llm", spec, "--fallback", "symbolic"]
    code, out, wall = _plan([*argv, "--time-limit", "10", "--trace", str(trace)])
    assert code == 0, out
    assert "valid plan" in out and wall < 10 + 5  # the stub stalls for 60 s
    data = json.loads(trace.read_text())
    budget = data["budget"]
    assert budget["decomposition_share"] == DECOMPOSITION_SHARE
    assert budget["decomposition_s"] == pytest.approx(10 * DECOMPOSITION_SHARE, rel=0.2)
    # The decomposition was cut at its share (not at the run's deadline) ...
    assert data["decompositions"][0]["timed_out"] is True
    assert budget["decomposition_used_s"] < 10 * DECOMPOSITION_SHARE + 1.5
    # ... and each sampling at its share of the sub-problem; the fallback made the plan.
    sub = data["subgoals"][0]["details"]
    assert sub["budget"]["model_share"] == MODEL_SHARE
    assert sub["budget"]["model_used_s"] < sub["budget"]["model_s"] + 1.5
    assert sub["fallback"] == "symbolic"
    assert "time share" in out and "assisted, not pure" in out


@pytest.mark.slow
def test_paper_mcts_without_fallback_fails_cleanly_on_a_slow_model(
    problem: tuple[str, str], slow_server: StubServer, api_key: None, tmp_path: Path
) -> None:
    """The paper's configuration (no fallback): the model may use the whole budget and the
    run fails at the decomposition, within the limit, with exit 1 and the reason."""
    trace = tmp_path / "t.json"
    spec = f"openai:stub-model?base_url={slow_server.url}&retries=0"
    argv = [*problem, "--method", "mcts", "--llm", spec, "--time-limit", "4"]
    code, out, wall = _plan([*argv, "--trace", str(trace)])
    assert code == 1, out
    assert wall < 4 + 5  # the stub stalls for 60 s
    assert "failed stage: decomposition: llm: time limit reached during decomposition" in out
    data = json.loads(trace.read_text())
    assert data["budget"]["decomposition_share"] is None
    # The whole budget went to the model: it was stopped at the run's deadline, not before.
    assert data["budget"]["decomposition_used_s"] > 4 * DECOMPOSITION_SHARE + 1


@pytest.mark.slow
def test_unreachable_server_is_named_when_the_fallback_plans(
    problem: tuple[str, str], api_key: None, tmp_path: Path
) -> None:
    """Connection refused on every call: the plan comes from the fallback and the summary
    and the result say the model was unreachable and why."""
    trace = tmp_path / "t.json"
    spec = f"openai:stub-model?base_url=http://127.0.0.1:{free_port()}/v1&retries=0"
    argv = [*problem, "--method", "mcts", "--llm", spec, "--fallback", "symbolic"]
    code, out, _ = _plan([*argv, "--time-limit", "30", "--trace", str(trace)])
    assert code == 0, out
    line = next(x for x in out.splitlines() if x.strip().startswith("model:"))
    assert line.strip().startswith(f"model: unreachable ({spec}: cannot reach")
    assert "refused" in line.lower()
    assert line.endswith("the plan came from the symbolic fallback")
    errors = json.loads(trace.read_text())["model_errors"]
    assert {e["stage"] for e in errors} == {"decomposition", "mcts-sampling"}
    assert all(e["kind"] == "LLMConnectionError" for e in errors)


# -- the same rules without a server: the planner and the MCTS planner on their own -----------


class _TimedOutDecomposer:
    """A decomposer whose model ran out of time: the undivided goal, ``timed_out``."""

    def __init__(self) -> None:
        self.budgets: list[Budget] = []

    @property
    def name(self) -> str:
        return "llm"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        self.budgets.append(budget)
        return Decomposition((tuple(goal),), {"decomposer": "llm"}, ok=False, timed_out=True)


class _DeadDecomposer(_TimedOutDecomposer):
    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        raise LLMConnectionError("cannot reach the model server at http://x (refused)")


def test_decomposition_gets_its_share_and_falls_back_to_the_undivided_goal() -> None:
    """With a share, the decomposer's budget is the share of the limit, and running out of it
    gives the undivided goal to the symbolic planner (a recorded decomposition fallback)."""
    dec = _TimedOutDecomposer()
    planner = NeuroSymbolicPlanner(dec, WeightedAStar(), max_depth=0, decomposition_share=0.25)
    result = planner.solve(generated("blocksworld-new", 3), Budget(time_s=40))
    assert result.solved
    assert dec.budgets[0].time_s == pytest.approx(10.0, abs=0.5)
    assert "time share (10.0 s) ran out: used the undivided goal" in result.details["fallback"]


def test_without_a_share_a_timed_out_decomposition_fails_the_run() -> None:
    """No share (the paper's MCTS without fallback): the decomposition had the whole budget,
    and running out of it fails the run at the decomposition stage, as a timeout."""
    dec = _TimedOutDecomposer()
    planner = NeuroSymbolicPlanner(dec, WeightedAStar(), max_depth=0)
    result = planner.solve(generated("blocksworld-new", 3), Budget(time_s=40))
    assert not result.solved and result.status.value == "timeout"
    assert dec.budgets[0].time_s == pytest.approx(40.0, abs=0.5)
    assert result.details["failure_stage"] == "decomposition"


def test_an_unreachable_decomposer_falls_back_only_with_a_share() -> None:
    """A model error in the decomposition: the undivided goal with a share, a failure without."""
    task = generated("blocksworld-new", 3)
    with_share = NeuroSymbolicPlanner(
        _DeadDecomposer(), WeightedAStar(), max_depth=0, decomposition_share=0.25
    )
    assert with_share.solve(task, Budget(time_s=40)).solved
    without = NeuroSymbolicPlanner(_DeadDecomposer(), WeightedAStar(), max_depth=0)
    result = without.solve(task, Budget(time_s=40))
    assert not result.solved and "cannot reach" in result.details["failure_reason"]


class _DeadlineModel:
    """Answers nothing useful; records each request's deadline (seconds left at the call)."""

    def __init__(self, fail: bool = False) -> None:
        self.left: list[float | None] = []
        self.fail = fail

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "deadline")

    def complete(self, request: LLMRequest) -> Completion:
        self.left.append(None if request.deadline is None else request.deadline.remaining())
        if self.fail:
            raise LLMConnectionError("cannot reach the model server (refused)")
        samples = tuple(
            Sample(index=i, text="", tokens=(), finish_reason=FinishReason.TIME)
            for i in request.sample_indices
        )
        return Completion(samples, Usage(0, 0, 0.0), "deadline")

    def info(self) -> object:
        raise NotImplementedError

    def close(self) -> None:
        pass


def _mcts(model: _DeadlineModel, share: float, with_fallback: bool) -> MCTSPlanner:
    return MCTSPlanner(
        model,  # type: ignore[arg-type]
        examples=(),
        ns=1,
        constrain="none",
        fallback=WeightedAStar() if with_fallback else None,
        model_share=share,
    )


def test_mcts_sampling_carries_its_share_as_a_deadline() -> None:
    """Each sampling call's deadline is the model share of the sub-problem's budget; the
    fallback then plans with the rest."""
    model = _DeadlineModel()
    result = _mcts(model, MODEL_SHARE, True).solve(
        generated("blocksworld-new", 3), Budget(time_s=20)
    )
    assert result.solved and result.details["fallback"] == "symbolic"
    left = model.left[0]
    assert left is not None and 20 * MODEL_SHARE - 1 < left <= 20 * MODEL_SHARE
    assert result.details["budget"]["model_s"] == pytest.approx(20 * MODEL_SHARE)


def test_mcts_without_fallback_gives_the_model_the_whole_budget() -> None:
    """The paper's configuration: the sampling deadline is the whole sub-problem budget."""
    model = _DeadlineModel()
    _mcts(model, 1.0, False).solve(generated("blocksworld-new", 3), Budget(time_s=20))
    left = model.left[0]
    assert left is not None and 19 < left <= 20


def test_methods_set_the_shares_only_with_a_fallback() -> None:
    """mcts with fallback=symbolic, symbolic and auto get shares; the paper's mcts none."""
    model = _DeadlineModel()
    paper = make_method("mcts", model=model)  # type: ignore[arg-type]
    assisted = make_method("mcts:fallback=symbolic", model=model)  # type: ignore[arg-type]
    symbolic = make_method("symbolic:decomposer=agenda")
    assert paper.decomposition_share is None  # type: ignore[attr-defined]
    assert assisted.decomposition_share == DECOMPOSITION_SHARE  # type: ignore[attr-defined]
    assert symbolic.decomposition_share == DECOMPOSITION_SHARE  # type: ignore[attr-defined]
    assert paper.subgoal_planner._model_share == 1.0  # type: ignore[attr-defined]
    assert assisted.subgoal_planner._model_share == MODEL_SHARE  # type: ignore[attr-defined]


def test_failed_model_calls_are_named_in_the_result() -> None:
    """Every call an LLMError: the result's details name the errors, by stage."""
    ledger = UsageLedger()
    model = _DeadlineModel(fail=True)
    method = make_method(
        "mcts:fallback=symbolic,decomposer=agenda",
        model=model,  # type: ignore[arg-type]
        ledger=ledger,
    )
    result = method.solve(generated("blocksworld-new", 3), Budget(time_s=30))
    assert result.solved
    errors = result.details["model_errors"]
    assert errors and {e["stage"] for e in errors} == {"mcts-sampling"}
    assert "refused" in errors[0]["message"]
    assert ledger.to_record()["error_count"] == len(model.left)


def test_a_shared_ledger_reports_each_run_its_own_errors() -> None:
    """A ledger shared by runs (a sweep) names in each result only that run's failed calls,
    also once more calls failed than the ledger keeps in full."""
    ledger = UsageLedger()
    model = _DeadlineModel(fail=True)
    earlier = ledger.meter(model, "earlier")  # type: ignore[arg-type]
    for _ in range(25):  # more failed calls than the ledger keeps
        with pytest.raises(LLMConnectionError):
            earlier.complete(model_request())
    method = make_method(
        "mcts:fallback=symbolic,decomposer=agenda",
        model=model,  # type: ignore[arg-type]
        ledger=ledger,
    )
    result = method.solve(generated("blocksworld-new", 3), Budget(time_s=30))
    stages = [e["stage"] for e in result.details["model_errors"]]
    assert stages and set(stages) == {"mcts-sampling"}
    assert ledger.error_count == 25 + len(stages)


def model_request() -> LLMRequest:
    from nsplan.llm import ChatMessage

    return LLMRequest(messages=(ChatMessage("user", "hi"),))
