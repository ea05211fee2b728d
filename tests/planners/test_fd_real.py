"""The real Fast Downward: plans are valid, optimal where promised, failures named right."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from nsplan.model import Task, validate
from nsplan.planners import BreadthFirstSearch, Budget, FastDownward, Status
from planners.planner_support import IPC, SMALL, blocks_task, blocksworld_task, shared_task

MakeFD = Callable[..., FastDownward]


@pytest.mark.parametrize("folder, problem", SMALL + IPC, ids=[f"{d}/{p}" for d, p in SMALL + IPC])
def test_lama_first_plans_are_valid(make_fd: MakeFD, folder: str, problem: str) -> None:
    """lama-first solves the small fixtures and the real IPC instances with valid plans."""
    task = shared_task(folder, problem)
    result = make_fd("lama-first").solve(task, Budget(30.0))
    assert result.status is Status.SOLVED_SATISFICING, result.message
    assert result.plan is not None
    report = validate(task, result.plan)
    assert report.valid, report.describe()
    assert result.cost == report.cost
    assert result.stats["expanded"] >= 1 and result.stats["generated"] >= 1
    assert result.planner_time_s is not None and 0 < result.planner_time_s <= result.wall_time_s


OPTIMAL_CASES = [
    *[("shared", folder, problem) for folder, problem in SMALL],
    ("shared", "ipc/blocksworld", "probBLOCKS-4-0.pddl"),
    ("shared", "ipc/blocksworld", "probBLOCKS-4-1.pddl"),
    *[("generated", str(n), str(seed)) for n, seed in [(4, 1), (5, 2), (5, 3), (6, 4)]],
]


def _case_task(kind: str, a: str, b: str) -> Task:
    return shared_task(a, b) if kind == "shared" else blocksworld_task(int(a), int(b))


@pytest.mark.parametrize("kind, a, b", OPTIMAL_CASES, ids=[f"{a}/{b}" for _, a, b in OPTIMAL_CASES])
def test_fdss1_agrees_with_breadth_first_on_optimal_length(
    make_fd: MakeFD, kind: str, a: str, b: str
) -> None:
    """seq-opt-fdss-1 and breadth-first search find plans of the same (optimal) length."""
    task = _case_task(kind, a, b)
    opt = make_fd("seq-opt-fdss-1").solve(task, Budget(30.0))
    bfs = BreadthFirstSearch().solve(task, Budget(30.0))
    assert opt.status is Status.SOLVED_OPTIMAL, opt.message
    assert bfs.status is Status.SOLVED_OPTIMAL, bfs.message
    assert opt.plan is not None and bfs.plan is not None
    assert validate(task, opt.plan).valid
    assert len(opt.plan) == len(bfs.plan)


def test_anytime_lama_is_valid_and_no_worse_than_lama_first(make_fd: MakeFD) -> None:
    """seq-sat-lama-2011 keeps its best plan, which is at most lama-first's cost."""
    task = shared_task("ipc/blocksworld", "probBLOCKS-5-0.pddl")
    first = make_fd("lama-first").solve(task, Budget(20.0))
    anytime = make_fd("seq-sat-lama-2011").solve(task, Budget(20.0))
    assert anytime.status is Status.SOLVED_SATISFICING, anytime.message
    assert anytime.plan is not None and validate(task, anytime.plan).valid
    assert first.cost is not None and anytime.cost is not None and anytime.cost <= first.cost


def test_free_form_search(make_fd: MakeFD) -> None:
    """A --search string runs as given; declared optimal, it reports optimal plans."""
    task = shared_task("blocksworld", "p01.pddl")
    result = make_fd(search="astar(lmcut())", optimal=True).solve(task, Budget(20.0))
    assert result.status is Status.SOLVED_OPTIMAL
    assert result.plan is not None and validate(task, result.plan).valid


@pytest.mark.parametrize("problem", ["unsolvable-cycle.pddl", "unsolvable-unreachable.pddl"])
@pytest.mark.parametrize(
    "config", [{"alias": "lama-first"}, {"alias": "seq-opt-fdss-1"}, {"search": "astar(blind())"}]
)
def test_unsolvable_is_reported_unsolvable(
    make_fd: MakeFD, problem: str, config: dict[str, str]
) -> None:
    """A complete search that runs dry proves unsolvability, and says so."""
    result = make_fd(**config).solve(blocks_task(problem), Budget(20.0))
    assert result.status is Status.UNSOLVABLE, result.message
    assert result.exit_code == 11 and result.plan is None


def test_incomplete_search_is_not_called_unsolvable(make_fd: MakeFD) -> None:
    """Enforced hill-climbing giving up on an unsolvable task is 'unsolved', not 'unsolvable'."""
    result = make_fd(search="ehc(ff())").solve(blocks_task("unsolvable-cycle.pddl"), Budget(20.0))
    assert result.status is Status.UNSOLVED_INCOMPLETE


def test_timeout_is_reported_as_timeout(make_fd: MakeFD) -> None:
    """Blind A* on 14 blocks cannot finish in a second: a timeout, within the budget."""
    start = time.monotonic()
    result = make_fd(search="astar(blind())").solve(blocks_task("blocks-14-hard.pddl"), Budget(1.0))
    elapsed = time.monotonic() - start
    assert result.status is Status.TIMEOUT, result.message
    assert elapsed < 1.0 + 2.5
    assert result.stderr_tail == ""


def test_out_of_memory_is_reported_as_such(make_fd: MakeFD) -> None:
    """Blind A* with 40 MB runs out of memory, which is neither a timeout nor an error."""
    task = blocks_task("blocks-14-hard.pddl")
    result = make_fd(search="astar(blind())").solve(task, Budget(30.0, memory_mb=40))
    assert result.status is Status.OUT_OF_MEMORY, result.message


def test_rejected_search_is_unsupported_with_stderr_tail(make_fd: MakeFD) -> None:
    """A search string the planner rejects comes back as UNSUPPORTED (the planner rejected
    the input; it used to be ERROR) carrying its stderr."""
    result = make_fd(search="astar(nonexistent())").solve(
        shared_task("blocksworld", "p01.pddl"), Budget(20.0)
    )
    assert result.status is Status.UNSUPPORTED
    assert result.exit_code == 33
    assert "nonexistent" in result.stderr_tail


def test_eight_problems_in_parallel_threads(make_fd: MakeFD, workdir_root: Path) -> None:
    """Eight concurrent calls, each in its own temp dir, give eight correct results."""
    tasks = [blocksworld_task(n, seed) for n, seed in zip(range(4, 12), range(8), strict=True)]
    planner = make_fd("lama-first")
    with ThreadPoolExecutor(max_workers=8) as pool:
        results = list(pool.map(lambda t: planner.solve(t, Budget(60.0)), tasks))
    for task, result in zip(tasks, results, strict=True):
        assert result.status is Status.SOLVED_SATISFICING, result.message
        assert result.plan is not None
        assert validate(task, result.plan).valid  # each plan is for its own task
    assert list(workdir_root.iterdir()) == []
