"""The planner interface: statuses, budgets, results, the registry and the public surface."""

from __future__ import annotations

import json
import types

import pytest

import nsplan.planners as planners
from nsplan.errors import ConfigError
from nsplan.model import Plan
from nsplan.planners import (
    PLANNERS,
    Budget,
    ModelUsage,
    Planner,
    PlanResult,
    SolvedBy,
    Status,
    UsageMark,
    make_planner,
)


def test_only_solved_statuses_are_solved() -> None:
    """Exactly the two solved statuses count as solved; giving up is not proof."""
    assert {s for s in Status if s.solved} == {Status.SOLVED_OPTIMAL, Status.SOLVED_SATISFICING}
    assert Status.UNSOLVABLE.value == "unsolvable-proven"
    assert len({s.value for s in Status}) == 8


@pytest.mark.parametrize("time_s, memory_mb", [(0, None), (-1.0, None), (1.0, 0), (1.0, -5)])
def test_budget_rejects_non_positive_limits(time_s: float, memory_mb: int | None) -> None:
    """A zero or negative limit is a configuration error, not a silent 'no limit'."""
    with pytest.raises(ConfigError):
        Budget(time_s=time_s, memory_mb=memory_mb)


def test_budget_is_frozen_and_hashable() -> None:
    """Budgets are values."""
    b = Budget(time_s=5.0, memory_mb=100)
    assert hash(b) == hash(Budget(5.0, 100))
    with pytest.raises(AttributeError):
        b.time_s = 1.0  # type: ignore[misc]


def test_result_plan_matches_status() -> None:
    """A solved result must carry a plan and an unsolved one must not."""
    with pytest.raises(ValueError):
        PlanResult(Status.SOLVED_OPTIMAL)
    with pytest.raises(ValueError):
        PlanResult(Status.TIMEOUT, plan=Plan())
    assert PlanResult(Status.SOLVED_SATISFICING, plan=Plan()).solved
    assert not PlanResult(Status.UNSOLVABLE).solved


def test_result_stats_are_read_only_and_record_is_json() -> None:
    """Stats cannot be changed after the fact; the record serialises to JSON."""
    stats = {"expanded": 3}
    r = PlanResult(Status.SOLVED_OPTIMAL, plan=Plan.of(["(a x)"]), cost=1.0, stats=stats)
    stats["expanded"] = 99
    assert r.stats["expanded"] == 3
    with pytest.raises(TypeError):
        r.stats["expanded"] = 4  # type: ignore[index]
    record = json.loads(json.dumps(r.to_record()))
    assert record["status"] == "solved-optimal"
    assert record["plan"] == ["(a x)"] and record["length"] == 1


def test_unsolved_result_always_says_where_and_why_it_failed() -> None:
    """A result without a plan names a stage (planning, unless its planner says) and a reason
    (its message, else its status); a solved result cannot carry either."""
    bare = PlanResult(Status.TIMEOUT, message="time limit reached")
    assert (bare.failure_stage, bare.failure_reason) == ("planning", "time limit reached")
    silent = PlanResult(Status.UNSOLVABLE)
    assert silent.failure_reason == "unsolvable-proven"
    named = PlanResult(Status.ERROR, failure_stage="decomposition", failure_reason="no model")
    assert (named.failure_stage, named.failure_reason) == ("decomposition", "no model")
    with pytest.raises(ValueError):
        PlanResult(Status.SOLVED_SATISFICING, plan=Plan(), failure_stage="planning")
    solved = PlanResult(Status.SOLVED_SATISFICING, plan=Plan())
    assert solved.failure_stage is None and solved.failure_reason is None


def test_record_carries_the_typed_fields() -> None:
    """to_record writes every typed field, JSON-able, null when unknown."""
    usage = ModelUsage(calls=2, prompt_tokens=7, stages=(("s", ModelUsage(calls=2)),))
    r = PlanResult(
        Status.SOLVED_SATISFICING,
        plan=Plan.of(["(a x)"]),
        fallback="symbolic",
        solved_by=SolvedBy(model=1, fallback=1),
        usage=usage,
    )
    record = json.loads(json.dumps(r.to_record()))
    assert record["fallback"] == "symbolic" and record["failure_stage"] is None
    assert record["solved_by"] == {"model": 1, "symbolic": 0, "fallback": 1, "resplit": 0}
    assert record["usage"]["calls"] == 2 and record["usage"]["stages"]["s"]["calls"] == 2
    plain = PlanResult(Status.UNSOLVABLE).to_record()
    assert plain["usage"] is None and plain["solved_by"] is None and plain["fallback"] is None


class _Stage:
    def __init__(self, calls: int, tokens: int) -> None:
        self.calls, self.samples, self.cached_samples = calls, calls, 0
        self.prompt_tokens, self.completion_tokens, self.wall_time_s = tokens, tokens, 0.5 * calls


class _Ledger:
    def __init__(self) -> None:
        self.by_stage: dict[str, _Stage] = {}
        self.error_count = 0

    def stages(self) -> dict[str, _Stage]:
        return dict(self.by_stage)


def test_usage_mark_reports_only_what_was_booked_since() -> None:
    """The usage of a solve is the ledger's difference since its mark, per stage and in
    total; stages without new calls are left out, failed calls counted apart."""
    ledger = _Ledger()
    ledger.by_stage["earlier"] = _Stage(3, 30)
    mark = UsageMark.of(ledger)
    ledger.by_stage["earlier"] = _Stage(3, 30)
    ledger.by_stage["sampling"] = _Stage(2, 8)
    ledger.error_count = 1
    usage = mark.usage(ledger)
    assert (usage.calls, usage.prompt_tokens, usage.wall_time_s, usage.errors) == (2, 8, 1.0, 1)
    assert [name for name, _ in usage.stages] == ["sampling"]
    assert UsageMark.of(ledger).usage(ledger) == ModelUsage()


def test_registry_is_explicit_and_complete() -> None:
    """The registry names the three planners the CLI offers."""
    assert set(PLANNERS) == {"fd", "bfs", "gbfs"}


@pytest.mark.parametrize("name", ["bfs", "gbfs"])
def test_registry_builds_planners_that_follow_the_protocol(name: str) -> None:
    """Every planner built by name satisfies the Planner protocol and keeps its name."""
    planner = make_planner(name)
    assert isinstance(planner, Planner)
    assert planner.name == name


def test_registry_fd_follows_the_protocol(fd_driver: object) -> None:
    """The Fast Downward planner satisfies the protocol too."""
    planner = make_planner("fd", alias="lama-first")
    assert isinstance(planner, Planner) and planner.name == "fd"


def test_unknown_planner_and_bad_options_are_config_errors() -> None:
    """A wrong name or option is bad input, reported as such."""
    with pytest.raises(ConfigError, match="unknown planner"):
        make_planner("astar")
    with pytest.raises(ConfigError, match="bad options"):
        make_planner("bfs", alias="lama-first")


def test_public_surface_is_all() -> None:
    """__all__ lists exactly the public names, and each exists."""
    assert sorted(planners.__all__) == sorted(
        n
        for n in vars(planners)
        if not n.startswith("_")
        and n != "annotations"
        and not isinstance(vars(planners)[n], types.ModuleType)  # submodules
    )
    for name in [
        "Budget",
        "PlanResult",
        "Status",
        "Planner",
        "make_planner",
        "solve_subproblem",
        "PLANNERS",
    ]:
        assert name in planners.__all__
