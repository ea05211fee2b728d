"""The planner interface: statuses, budgets, results, the registry and the public surface."""

from __future__ import annotations

import json

import pytest

import nsplan.planners as planners
from nsplan.errors import ConfigError
from nsplan.model import Plan
from nsplan.planners import PLANNERS, Budget, Planner, PlanResult, Status, make_planner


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
        and n
        not in {
            "annotations",
            "base",
            "fast_downward",
            "locate",
            "registry",
            "search",
            "subproblem",
        }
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
