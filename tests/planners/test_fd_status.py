"""Fast Downward's exit codes, plan files and logs mapped onto results (with a fake driver).

The fake driver exits with a chosen code and writes chosen files, which tests the mapping
itself; test_fd_real.py checks the same statuses against the real planner.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.model import Task
from nsplan.planners import Budget, FastDownward, PlanResult, Status
from nsplan.planners.fast_downward import classify_exit, parse_log
from planners.planner_support import fake_environ, shared_task

PLAN = "(pick-up a)\n(stack a b)\n; cost = 2 (unit cost)\n"


@pytest.fixture
def task() -> Task:
    return shared_task("blocksworld", "p01.pddl")


def run_fake(
    fake_driver: Path,
    root: Path,
    task: Task,
    budget: Budget | None = None,
    alias: str | None = "lama-first",
    **spec: object,
) -> PlanResult:
    env = fake_environ(fake_driver.parent, **spec)
    fd = FastDownward(alias, driver=fake_driver, workdir_root=root, environ=env)
    return fd.solve(task, budget or Budget(10.0))


EXIT_CLASSES = [
    (10, Status.UNSOLVABLE),
    (11, Status.UNSOLVABLE),
    (12, Status.UNSOLVED_INCOMPLETE),
    (13, Status.UNSOLVED_INCOMPLETE),
    (20, Status.OUT_OF_MEMORY),
    (22, Status.OUT_OF_MEMORY),
    (21, Status.TIMEOUT),
    (23, Status.TIMEOUT),
    (24, Status.TIMEOUT),
    (232, Status.TIMEOUT),  # a child killed by SIGXCPU, passed on by the driver
    *[(code, Status.ERROR) for code in (30, 32, 35, 36, 37)],
    # Input errors: the translator (31) or search (33) rejected the input, or the search
    # does not support the task (34): the planner rejected the input.
    *[(code, Status.UNSUPPORTED) for code in (31, 33, 34)],
    (0, Status.ERROR),  # "success" without a plan file
    (1, Status.ERROR),  # a Python traceback in the driver
    (247, Status.ERROR),  # SIGKILL: hard CPU limit or the OOM killer, cannot tell
    (99, Status.ERROR),
]


@pytest.mark.parametrize("code, status", EXIT_CLASSES, ids=[str(c) for c, _ in EXIT_CLASSES])
def test_exit_code_without_plan(
    fake_driver: Path, workdir_root: Path, task: Task, code: int, status: Status
) -> None:
    """Every exit-code class without a plan maps to its status; errors and rejections keep
    stderr's tail."""
    result = run_fake(fake_driver, workdir_root, task, exit=code, stderr="boom\nlast words\n")
    assert result.status is status
    assert result.plan is None and result.exit_code == code
    assert result.message
    if status in (Status.ERROR, Status.UNSUPPORTED):
        assert result.stderr_tail.endswith("last words")
    else:
        assert result.stderr_tail == ""


@pytest.mark.parametrize("code", [0, 1, 2, 3, 23])
def test_plan_file_means_solved(
    fake_driver: Path, workdir_root: Path, task: Task, code: int
) -> None:
    """A complete plan file is a solution whatever limit the planner hit afterwards."""
    result = run_fake(fake_driver, workdir_root, task, exit=code, plans={"sas_plan": PLAN})
    assert result.status is Status.SOLVED_SATISFICING
    assert result.plan is not None
    assert [str(s) for s in result.plan] == ["(pick-up a)", "(stack a b)"]
    assert result.cost == 2.0
    assert bool(result.message) == (code != 0)


def test_optimal_config_reports_optimal(fake_driver: Path, workdir_root: Path, task: Task) -> None:
    """A plan from an optimal configuration is reported optimal (exit 2: earlier searches of
    the portfolio ran out of time, a later one proved its plan optimal)."""
    result = run_fake(
        fake_driver,
        workdir_root,
        task,
        Budget(20.0),
        alias="seq-opt-fdss-1",
        exit=2,
        plans={"sas_plan": PLAN},
    )
    assert result.status is Status.SOLVED_OPTIMAL


def test_anytime_keeps_the_cheapest_plan(fake_driver: Path, workdir_root: Path, task: Task) -> None:
    """Of sas_plan.1, .2, ... the cheapest complete one is kept; a cut-off file is ignored."""
    plans = {
        "sas_plan.1": "(a)\n(b)\n(c)\n; cost = 3 (unit cost)\n",
        "sas_plan.2": "(a)\n(b)\n; cost = 2 (unit cost)\n",
        "sas_plan.3": "(a)\n",  # killed while writing
    }
    result = run_fake(
        fake_driver, workdir_root, task, alias="seq-sat-lama-2011", exit=23, plans=plans
    )
    assert result.status is Status.SOLVED_SATISFICING
    assert result.cost == 2.0 and result.plan is not None and len(result.plan) == 2


def test_truncated_plan_alone_is_not_a_solution(
    fake_driver: Path, workdir_root: Path, task: Task
) -> None:
    """A plan file without Fast Downward's closing cost line does not count."""
    result = run_fake(fake_driver, workdir_root, task, exit=23, plans={"sas_plan": "(a)\n"})
    assert result.status is Status.TIMEOUT


def test_empty_portfolio_is_a_timeout(fake_driver: Path, workdir_root: Path, task: Task) -> None:
    """The driver's assertion when a portfolio has no time for any search reads as timeout."""
    result = run_fake(
        fake_driver,
        workdir_root,
        task,
        Budget(12.0),
        alias="seq-opt-fdss-1",
        exit=1,
        stdout="Exit codes: []\n",
        stderr="AssertionError: Error: Unhandled exit codes: set()\n",
    )
    assert result.status is Status.TIMEOUT


def test_command_line_limits_and_files(
    fake_driver: Path, workdir_root: Path, task: Task, tmp_path: Path
) -> None:
    """The driver runs in a fresh dir holding the PDDL files, with whole-second limits."""
    argv_out = tmp_path / "argv.json"
    run_fake(
        fake_driver,
        workdir_root,
        task,
        Budget(2.5, 512),
        argv_out=str(argv_out),
        plans={"sas_plan": PLAN},
    )
    seen = json.loads(argv_out.read_text())
    argv = seen["argv"]
    # A single search gets one second more than the budget (the driver rounds down).
    assert argv[argv.index("--overall-time-limit") + 1] == "4s"
    assert argv[argv.index("--overall-memory-limit") + 1] == "512M"
    assert argv[argv.index("--alias") + 1] == "lama-first"
    assert argv[-2:] == ["domain.pddl", "problem.pddl"]
    assert Path(seen["cwd"]).parent == workdir_root
    assert {"domain.pddl", "problem.pddl"} <= set(seen["files"])
    assert (Path(seen["cwd"]) / "problem.pddl").exists() is False  # removed afterwards


def test_portfolio_gets_the_budget_itself(
    fake_driver: Path, workdir_root: Path, task: Task, tmp_path: Path
) -> None:
    """A portfolio divides its limit, so it gets the budget rounded up, no extra second."""
    argv_out = tmp_path / "argv.json"
    run_fake(
        fake_driver,
        workdir_root,
        task,
        Budget(12.2),
        alias="seq-opt-fdss-1",
        argv_out=str(argv_out),
        plans={"sas_plan": PLAN},
    )
    argv = json.loads(argv_out.read_text())["argv"]
    assert argv[argv.index("--overall-time-limit") + 1] == "13s"


def test_free_form_search_goes_after_the_files(
    fake_driver: Path, workdir_root: Path, task: Task, tmp_path: Path
) -> None:
    """A --search string follows the PDDL files on the driver's command line."""
    argv_out = tmp_path / "argv.json"
    env = fake_environ(fake_driver.parent, argv_out=str(argv_out), exit=12)
    fd = FastDownward(
        search="astar(blind())", driver=fake_driver, workdir_root=workdir_root, environ=env
    )
    result = fd.solve(task, Budget(None))
    argv = json.loads(argv_out.read_text())["argv"]
    assert argv[-4:] == ["domain.pddl", "problem.pddl", "--search", "astar(blind())"]
    assert "--overall-time-limit" not in argv
    assert result.config == "search:astar(blind())"


def test_wall_clock_kill_stops_the_whole_process_group(
    fake_driver: Path, workdir_root: Path, task: Task, tmp_path: Path
) -> None:
    """A driver that ignores its limits is killed with its children; the status is timeout."""
    pid_file = tmp_path / "child.pid"
    start = time.monotonic()
    result = run_fake(
        fake_driver, workdir_root, task, Budget(0.5), sleep=60, child_pid_out=str(pid_file)
    )
    assert time.monotonic() - start < 5
    assert result.status is Status.TIMEOUT and result.exit_code is None
    assert "wall-clock" in result.message
    child = int(pid_file.read_text())
    assert _gone(child)


def test_wall_clock_kill_keeps_an_anytime_plan(
    fake_driver: Path, workdir_root: Path, task: Task
) -> None:
    """Plans written before the kill are kept."""
    result = run_fake(
        fake_driver,
        workdir_root,
        task,
        Budget(0.5),
        alias="seq-sat-lama-2011",
        sleep=60,
        plans={"sas_plan.1": PLAN},
    )
    assert result.status is Status.SOLVED_SATISFICING and result.cost == 2.0


def test_small_budget_for_a_portfolio_is_rejected(
    fake_driver: Path, workdir_root: Path, task: Task
) -> None:
    """seq-opt-fdss-1 with less than 12 s would run no search at all: say so up front."""
    with pytest.raises(ConfigError, match="at least 12 s"):
        run_fake(fake_driver, workdir_root, task, Budget(5.0), alias="seq-opt-fdss-1")
    with pytest.raises(ConfigError):
        run_fake(fake_driver, workdir_root, task, Budget(None), alias="seq-opt-fdss-1")


def test_bad_configuration_names(fake_driver: Path) -> None:
    """Unknown aliases, alias plus search, and an empty search are configuration errors."""
    with pytest.raises(ConfigError, match="unknown Fast Downward alias"):
        FastDownward("lama-last", driver=fake_driver)
    with pytest.raises(ConfigError):
        FastDownward("lama-first", search="astar(blind())", driver=fake_driver)
    with pytest.raises(ConfigError):
        FastDownward(search="  ", driver=fake_driver)


def test_classify_never_calls_giving_up_unsolvable() -> None:
    """Only 10 and 11 are proofs; every other code maps to something else."""
    for code in [*range(0, 10), *range(12, 40), 232, 247, 255, -9]:
        assert classify_exit(code, killed=False)[0] is not Status.UNSOLVABLE
    assert classify_exit(None, killed=True)[0] is Status.TIMEOUT


LOG = """\
Done! [0.010s CPU, 0.009s wall-clock]
[t=0.1s, 10 KB] Expanded 10 state(s).
[t=0.1s, 10 KB] Generated 24 state(s).
[t=0.1s, 10 KB] Expanded 18 state(s).
[t=0.1s, 10 KB] Cumulative statistics:
[t=0.1s, 10 KB] Expanded 28 state(s).
[t=0.1s, 10 KB] Evaluated 30 state(s).
[t=0.1s, 10 KB] Generated 60 state(s).
[t=0.1s, 10 KB] Search time: 0.25s
[t=0.1s, 10 KB] Total time: 0.5s
Peak memory: 10548 KB
[t=0.2s, 10 KB] Expanded 5 state(s).
[t=0.2s, 10 KB] Generated 7 state(s).
[t=0.2s, 10 KB] Search time: 0.125s
[t=0.2s, 10 KB] Total time: 0.25s
Peak memory: 20000 KB
INFO     Planner time: 1.25s
"""


def test_log_statistics_last_within_a_search_summed_across_searches() -> None:
    """An iterated search's cumulative figures win; portfolio components add up."""
    stats = parse_log(LOG)
    assert stats["expanded"] == 28 + 5 and stats["generated"] == 60 + 7
    assert stats["evaluated"] == 30
    assert stats["search_time_s"] == pytest.approx(0.375)
    assert stats["searches"] == 2
    assert stats["peak_memory_kb"] == 20000
    assert stats["translate_time_s"] == pytest.approx(0.009)
    assert stats["planner_time_s"] == pytest.approx(1.25)
    assert parse_log("nothing useful\n") == {}


def _gone(pid: int, wait_s: float = 3.0) -> bool:
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:  # a zombie waiting for init to reap it is dead too
            if Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z":
                return True
        except OSError:
            return True
        time.sleep(0.05)
    return False
