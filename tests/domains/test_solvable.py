"""Fast Downward (lama-first) solves generated problems within 10 s, and its plans validate.

The tests solve a seeded sample (one problem per domain and sweep size, spread over the
indices); the whole sweep, 30 problems per size, is benchmarks/bench_sweep_solve.py. Every
problem's solvability is already proved without a planner by its witness plan
(test_witness.py), so repeating the 780 planner runs here bought CI minutes, not assurance.
"""

from __future__ import annotations

import pytest

from domains.sampling import sample_id, sweep_sample
from nsplan.domains import DOMAINS, BenchmarkDomain, GeneratedProblem
from nsplan.errors import PlannerNotFoundError
from nsplan.model import validate
from nsplan.pddl import parse_task
from nsplan.planners import Budget, Planner, Status, make_planner

BUDGET = Budget(time_s=10.0)


@pytest.fixture(scope="module")
def lama() -> Planner:
    """Fast Downward lama-first; tests are skipped, with the reason, if it is not installed."""
    try:
        return make_planner("fd", alias="lama-first")
    except PlannerNotFoundError as exc:
        pytest.skip(f"Fast Downward not installed: {exc}")


def _solve(planner: Planner, d: BenchmarkDomain, p: GeneratedProblem) -> int:
    task = parse_task(d.domain_pddl, p.problem_pddl, problem_source=p.name)
    result = planner.solve(task, BUDGET)
    assert result.status.solved, f"{p.name}: {result.status.value}"
    assert result.plan is not None
    report = validate(task, result.plan)
    assert report.valid, f"{p.name}: {report.describe()}"
    return len(result.plan)


@pytest.mark.parametrize("pick", sweep_sample(), ids=sample_id)
def test_sampled_problem_is_solved_and_the_plan_validates(
    lama: Planner, pick: tuple[str, int, int]
) -> None:
    """One problem per domain and sweep size: lama-first solves it in 10 s; the plan is valid."""
    name, n, index = pick
    d = DOMAINS[name]
    _solve(lama, d, d.generate(n, 0, index))


def test_optimal_length_is_at_most_the_witness_length() -> None:
    """An optimal planner's length on a tiny problem is positive and no longer than the witness."""
    from nsplan.domains.optimal import optimal_lengths

    try:
        planner = make_planner("fd", alias="seq-opt-lmcut")
    except PlannerNotFoundError as exc:
        pytest.skip(f"Fast Downward not installed: {exc}")
    lengths = optimal_lengths(planner, time_s=20.0)
    for name in ("blocksworld-new", "gripper-new", "barman-new"):
        d = DOMAINS[name]
        p = d.generate(2 if name != "blocksworld-new" else 3, 0, 1)
        found = lengths(d, p)
        assert found is not None and 0 < found <= len(d.witness_plan(p))
        too_big = d.generate(d.optimal_max_n + 1, 0, 0)
        assert lengths(d, too_big) is None


class _Unsolved:
    name = "never"

    def solve(self, task: object, budget: Budget) -> object:
        from nsplan.planners import PlanResult

        return PlanResult(status=Status.TIMEOUT, plan=None)


def test_optimal_length_is_none_unless_proven_optimal() -> None:
    """A planner that gives up yields no length (null in the records), never a guess."""
    from nsplan.domains.optimal import optimal_lengths

    d = DOMAINS["gripper-new"]
    assert optimal_lengths(_Unsolved(), time_s=1.0)(d, d.generate(2, 0, 0)) is None  # type: ignore[arg-type]
