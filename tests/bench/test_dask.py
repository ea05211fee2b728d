"""Sweeps on a real Dask LocalCluster on 127.0.0.1, on worker processes that stay alive."""

from __future__ import annotations

import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from nsplan.bench import BenchConfig, DaskExecutor, LocalExecutor, read_records, run_sweep
from nsplan.bench.dask import PLUGIN_NAME, plugin_name

distributed = pytest.importorskip("distributed", reason="the bench extra (dask) is needed")

pytestmark = pytest.mark.slow

SMALL = {
    "domains": "gripper-new,blocksworld-new",
    "ns": "2..3",
    "problems": 1,
    "methods": "fd:alias=lama-first,symbolic:decomposer=agenda",
    "time_limit_s": 30.0,
}
#: A worker that crashes (SIGSEGV) on its first item if it is the first to claim the marker
#: file argv[1], and serves like ``python -m nsplan.bench`` otherwise: exactly one crash.
CRASH_ONCE = """
import os, signal, sys
try:
    os.close(os.open(sys.argv[1], os.O_CREAT | os.O_EXCL))
except FileExistsError:
    from nsplan.bench.__main__ import serve
    sys.exit(serve(int(sys.argv[2])))
sys.stdin.readline()
os.kill(os.getpid(), signal.SIGSEGV)
"""


def _cluster(n_workers: int) -> Any:
    return distributed.LocalCluster(
        n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    )  # fmt: skip


def _pool_state(address: str, name: str) -> dict[str, tuple[int, list[int]]]:
    """Return, per Dask worker, how many processes its pool started and the live ones' pids."""

    def state(dask_worker: Any) -> tuple[int, list[int]]:
        pool = dask_worker.plugins[name].pool
        return pool.started, pool.pids()

    with distributed.Client(address) as client:
        result: dict[str, tuple[int, list[int]]] = client.run(state)
    return result


def _marked(mark: str) -> set[int]:
    """Return the pids of the processes whose environment holds ``mark`` (ps shows it)."""
    out = subprocess.run(
        ["ps", "-e", "e", "-ww", "-o", "pid=,args="], capture_output=True, text=True, check=True
    ).stdout
    return {int(line.split()[0]) for line in out.splitlines() if mark in line.split()[1:]}


def _marked_command(mark: str, *argv: str) -> tuple[str, ...]:
    """A worker command whose process and every child carry ``mark`` in their environment."""
    return ("env", mark, sys.executable, *argv)


def _wait_until_none(
    mark: str, keep: frozenset[int] = frozenset(), within_s: float = 5.0
) -> set[int]:
    """Wait until no process but ``keep`` holds ``mark``; return those left at the end."""
    deadline = time.monotonic() + within_s
    while (left := _marked(mark) - keep) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def _outcomes(run_dir: Path) -> dict[str, tuple[Any, ...]]:
    return {
        r["key"]: (r["success"], r["status"], r["plan_length"], tuple(r["plan"] or ()))
        for r in read_records(run_dir / "results.jsonl")
    }


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """Two single-threaded Dask worker processes, shared by the sweeps of this module."""
    with _cluster(2) as c:
        yield c


@pytest.fixture(scope="module")
def serial_cluster() -> Iterator[Any]:
    """One single-threaded Dask worker: items run one after another, in submission order."""
    with _cluster(1) as c:
        yield c


def test_dask_gives_the_local_records_and_a_second_sweep_reuses_the_processes(
    cluster: Any, tmp_path: Path
) -> None:
    """Same successes, statuses and plans as the local workers; sweep two starts no process."""
    config = BenchConfig.build(**SMALL)
    run_sweep(config, tmp_path / "local", LocalExecutor(jobs=2))
    address = cluster.scheduler_address
    run_sweep(config, tmp_path / "dask1", DaskExecutor(address))
    first = _pool_state(address, PLUGIN_NAME)
    run_sweep(config, tmp_path / "dask2", DaskExecutor(address))
    second = _pool_state(address, PLUGIN_NAME)
    local = _outcomes(tmp_path / "local")
    assert len(local) == 8 and all(ok for ok, *_ in local.values())
    assert _outcomes(tmp_path / "dask1") == local == _outcomes(tmp_path / "dask2")
    # One process per Dask worker thread, started once, alive across both sweeps.
    assert len(first) == 2 and all(
        started == 1 and len(pids) == 1 for started, pids in first.values()
    )
    assert second == first
    for r in read_records(tmp_path / "dask2" / "results.jsonl"):
        assert 0 <= r["overhead_s"] <= r["harness_time_s"]


def test_an_overrunning_item_is_a_timeout_and_the_next_item_runs(
    serial_cluster: Any, tmp_path: Path
) -> None:
    """A search past its hard limit is killed with its group; a new process runs the next."""
    mark = f"NSPLAN_TEST_MARK={uuid.uuid4().hex}"
    command = _marked_command(mark, "-m", "nsplan.bench")
    config = BenchConfig.build(
        domains="barman-new", ns="5", problems=2, methods="fd,fd:alias=lama-first",
        time_limit_s=60.0,
    )  # fmt: skip
    limits = {"fd": 0.5, "fd:alias=lama-first": 60.0}
    executor = DaskExecutor(
        serial_cluster.scheduler_address,
        hard_limit=lambda item: limits[item.method.label],
        worker_command=command,
    )
    run_sweep(config, tmp_path / "run", executor)
    records = read_records(tmp_path / "run" / "results.jsonl")
    assert [(r["method"], r["status"], r["success"]) for r in records] == [
        ("fd", "timeout", False), ("fd:alias=lama-first", "solved-satisficing", True),
    ] * 2  # fmt: skip
    assert all("killed after" in r["failure_reason"] for r in records if r["method"] == "fd")
    # Each timeout cost its process; the next item ran on a new one (1 + 2 started).
    [(started, pids)] = _pool_state(serial_cluster.scheduler_address, plugin_name(command)).values()
    assert started == 3 and len(pids) == 1
    # Nothing of the killed workers lives on: no worker, no Fast Downward search.
    assert _wait_until_none(mark, keep=frozenset(pids)) == set()


def test_a_crashed_worker_is_an_error_and_is_replaced(serial_cluster: Any, tmp_path: Path) -> None:
    """A worker killed by SIGSEGV mid-item is an error record; a new process runs the rest."""
    command = (sys.executable, "-c", CRASH_ONCE, str(tmp_path / "crashed"))
    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=3, methods="fd:alias=lama-first"
    )
    executor = DaskExecutor(serial_cluster.scheduler_address, worker_command=command)
    run_sweep(config, tmp_path / "run", executor)
    records = read_records(tmp_path / "run" / "results.jsonl")
    assert [r["success"] for r in records] == [False, True, True]
    assert records[0]["status"] == "error"
    assert records[0]["failure_stage"] == "worker"
    assert records[0]["failure_reason"] == "worker exited with code -11"
    [(started, pids)] = _pool_state(serial_cluster.scheduler_address, plugin_name(command)).values()
    assert started == 2 and len(pids) == 1


def test_plugin_teardown_and_closing_the_cluster_leave_no_worker_process(tmp_path: Path) -> None:
    """Removing the plugin stops its processes (ps shows none), and so does closing the cluster."""
    mark = f"NSPLAN_TEST_MARK={uuid.uuid4().hex}"
    command = _marked_command(mark, "-m", "nsplan.bench")
    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=1, methods="fd:alias=lama-first"
    )
    with _cluster(1) as c:
        executor = DaskExecutor(c.scheduler_address, worker_command=command)
        run_sweep(config, tmp_path / "run", executor)
        [(_, pids)] = _pool_state(c.scheduler_address, plugin_name(command)).values()
        assert _marked(mark) == set(pids) and len(pids) == 1
        with distributed.Client(c.scheduler_address) as client:
            client.unregister_worker_plugin(plugin_name(command))
            assert _wait_until_none(mark, within_s=2.0) == set()
            run_sweep(config, tmp_path / "again", executor)  # registers the plugin anew
            assert len(_marked(mark)) == 1
    assert _wait_until_none(mark, within_s=2.0) == set()
    assert read_records(tmp_path / "run" / "results.jsonl")[0]["success"] is True
    assert read_records(tmp_path / "again" / "results.jsonl")[0]["success"] is True
