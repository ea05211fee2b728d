"""A small sweep end to end: records, resume after a kill, timeouts, crashes (Dask: test_dask)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from nsplan.bench import BenchConfig, LocalExecutor, read_records, run_sweep
from nsplan.cli import main

SMALL = {
    "domains": "gripper-new,blocksworld-new",
    "ns": "2..3",
    "problems": 2,
    "methods": "fd:alias=lama-first,symbolic:decomposer=agenda",
}
KEYS = 2 * 2 * 2 * 2


def _config(**kw: Any) -> BenchConfig:
    return BenchConfig.build(**{**SMALL, "time_limit_s": 30.0, **kw})


def _outcomes(run_dir: Path) -> dict[str, bool]:
    return {r["key"]: r["success"] for r in read_records(run_dir / "results.jsonl")}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small sweep, run once with two local workers."""
    run_dir = tmp_path_factory.mktemp("bench") / "run"
    summary = run_sweep(_config(), run_dir, LocalExecutor(jobs=2))
    assert summary.total == KEYS and summary.ran == KEYS and summary.skipped == 0
    return run_dir


@pytest.mark.slow
def test_small_sweep_records_every_run_validated(small_run: Path) -> None:
    """Every (domain, n, problem, method) gets one record; success comes from the validator."""
    records = read_records(small_run / "results.jsonl")
    assert len(records) == KEYS == len({r["key"] for r in records})
    for r in records:
        assert r["success"] is True, r
        assert r["plan_length"] == len(r["plan"]) > 0
        assert r["time_total_s"] > 0 and r["overhead_s"] >= 0
        assert r["config_hash"] == _config().config_hash
        assert r["nsplan_version"]
    # The planner's word is not enough: the record's plan validates on the original task.
    from nsplan.domains import get_domain
    from nsplan.model import parse_plan, validate
    from nsplan.pddl import parse_task

    r = records[0]
    d = get_domain(r["domain"])
    task = parse_task(d.domain_pddl, d.generate(r["n"], r["seed"], r["index"]).problem_pddl)
    assert validate(task, parse_plan("\n".join(r["plan"]))).valid


@pytest.mark.slow
def test_rerun_skips_everything_and_report_is_written(small_run: Path) -> None:
    """The same command again runs nothing; `nsplan report` writes figure and tables."""
    summary = run_sweep(_config(), small_run, LocalExecutor(jobs=1))
    assert summary.ran == 0 and summary.skipped == KEYS
    assert main(["report", str(small_run), "--out", str(small_run / "rep")]) == 0
    assert (small_run / "rep" / "figure.png").stat().st_size > 1000
    assert "symbolic:decomposer=agenda" in (small_run / "rep" / "table.md").read_text()


@pytest.mark.slow
def test_resume_after_kill_gives_the_same_records_without_duplicates(
    small_run: Path, tmp_path: Path
) -> None:
    """Kill the sweep midway (SIGKILL), rerun it: same keys and successes, no duplicates."""
    run_dir = tmp_path / "run"
    argv = [
        sys.executable, "-m", "nsplan", "bench", "--domains", SMALL["domains"], "--n",
        SMALL["ns"], "--problems", "2", "--methods", SMALL["methods"], "--out", str(run_dir),
        "--time-limit", "30", "--no-progress",
    ]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, start_new_session=True)
    results = run_dir / "results.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if results.exists() and results.read_bytes().count(b"\n") >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = results.read_bytes().count(b"\n")
    assert 3 <= partial < KEYS
    time.sleep(0.5)  # the worker dies with its parent (parent-death signal)
    assert subprocess.run(argv, env=env, stdout=subprocess.DEVNULL).returncode == 0
    records = read_records(results)
    assert len(records) == KEYS == len({r["key"] for r in records})
    assert _outcomes(run_dir) == _outcomes(small_run)


@pytest.mark.slow
def test_a_runaway_run_is_killed_and_recorded_as_a_timeout(tmp_path: Path) -> None:
    """A run past its hard wall-time limit is killed; the sweep records it and goes on."""
    config = BenchConfig.build(
        domains="barman-new", ns="5", problems=1, methods="fd,fd:alias=lama-first",
        time_limit_s=60.0,
    )  # fmt: skip
    limits = {"fd": 0.5, "fd:alias=lama-first": 60.0}
    executor = LocalExecutor(jobs=1, hard_limit=lambda item: limits[item.method.label])
    run_sweep(config, tmp_path / "run", executor)
    by_method = {r["method"]: r for r in read_records(tmp_path / "run" / "results.jsonl")}
    assert by_method["fd"]["success"] is False
    assert by_method["fd"]["status"] == "timeout"
    assert "killed after" in by_method["fd"]["failure_reason"]
    assert by_method["fd:alias=lama-first"]["success"] is True


def test_a_worker_crash_is_a_recorded_failure(tmp_path: Path) -> None:
    """A worker that dies mid-run is a failure record naming its exit code; the sweep goes on."""
    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=2, methods="fd:alias=lama-first"
    )
    crash = (
        sys.executable,
        "-c",
        "import sys; sys.stdin.readline(); print('boom', file=sys.stderr); sys.exit(7)",
    )
    summary = run_sweep(config, tmp_path / "run", LocalExecutor(jobs=1, worker_command=crash))
    records = read_records(tmp_path / "run" / "results.jsonl")
    assert summary.ran == 2 and len(records) == 2
    for r in records:
        assert r["success"] is False and r["failure_stage"] == "worker"
        assert r["failure_reason"] == "worker exited with code 7: boom"


def test_bench_cli_bad_input_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Unknown methods or domains and bad ranges exit 2 with one clear line."""
    base = ["bench", "--out", str(tmp_path / "r"), "--no-progress"]
    cases = [
        ["--domains", "nosuch", "--methods", "fd"],
        ["--domains", "gripper-new", "--methods", "nosuch"],
        ["--domains", "gripper-new", "--methods", "mcts:nosuch=3"],
        ["--domains", "gripper-new", "--methods", "fd", "--n", "9..2"],
        ["--domains", "gripper-new", "--methods", "fd", "--jobs", "0"],
    ]
    for extra in cases:
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert err.startswith("nsplan: error:") and "Traceback" not in err
    assert main(["report", str(tmp_path / "missing")]) == 2
