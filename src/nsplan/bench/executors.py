"""Where work items run: local worker processes, or a Dask distributed cluster.

Both executors run each item in a ``python -m nsplan.bench`` process, so that a runaway
problem can be killed (its whole process group: a Fast Downward search included) without
taking the sweep down, and a crash of native code is a recorded failure of that item.

* ``LocalExecutor(jobs)`` keeps ``jobs`` long-lived workers, so a worker loads the model
  once and the per-item overhead is a JSON line each way.
* ``DaskExecutor(address)`` submits each item to a Dask cluster (``distributed.Client``);
  on the Dask worker it runs in a fresh worker process with the same wall-time limit. Dask
  owns scheduling, retries of lost workers and scale-out; nsplan owns only the item.

The hard wall-time limit of an item is its ``time_limit_s`` (which its planner's budget
honours by itself) plus a grace period, after which the worker is killed and the item is
recorded as a timeout.
"""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import IO, Any, Protocol

from nsplan.bench.config import WorkItem
from nsplan.bench.work import failure_record
from nsplan.errors import ConfigError
from nsplan.external.process import child_setup

__all__ = ["DaskExecutor", "Executor", "LocalExecutor", "check_scheduler_address", "hard_limit_s"]

OnRecord = Callable[[dict[str, Any]], None]

#: Extra wall time an item gets past its planner's own limit before its worker is killed.
GRACE_S = 10.0
#: Wall time of an item with no time limit before its worker is killed anyway (a day).
NO_LIMIT_S = 86_400.0


def hard_limit_s(item: WorkItem) -> float:
    """Return the wall time after which an item's worker is killed."""
    if item.time_limit_s is None:
        return NO_LIMIT_S
    return item.time_limit_s * 1.2 + GRACE_S


class Executor(Protocol):
    """Runs items and reports each record as it finishes."""

    def run(self, items: Iterable[WorkItem], on_record: OnRecord) -> None:
        """Run every item; call ``on_record`` once per item, in completion order."""
        ...


class _Worker:
    """One worker process in its own process group, fed one item at a time."""

    def __init__(self, command: Sequence[str]) -> None:
        read_fd, write_fd = os.pipe()
        # stderr goes to a file, not a pipe: native libraries may write more than a pipe holds.
        self.log = tempfile.TemporaryFile(prefix="nsplan-worker-")
        self.proc = subprocess.Popen(
            [*command, str(write_fd)],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=self.log,
            pass_fds=(write_fd,),
            start_new_session=True,
            # Die with the parent (Linux), even when it is SIGKILLed: no orphaned searches.
            preexec_fn=child_setup(parent_death_signal=True, memory_mb=None),
            text=True,
        )
        os.close(write_fd)
        self.results: IO[str] = os.fdopen(read_fd, "r", encoding="utf-8")
        self.item: WorkItem | None = None
        self.started = 0.0
        self._buffer = ""

    def send(self, item: WorkItem, now: float) -> None:
        assert self.proc.stdin is not None
        self.item, self.started = item, now
        self.proc.stdin.write(json.dumps(item.to_record()) + "\n")
        self.proc.stdin.flush()

    def read_record(self) -> dict[str, Any] | None:
        """Read one record line; None when the worker died (EOF)."""
        line = self.results.readline()
        if not line.endswith("\n"):
            return None
        record: dict[str, Any] = json.loads(line)
        return record

    def stderr_tail(self) -> str:
        with contextlib.suppress(OSError, ValueError):
            self.log.seek(max(0, self.log.seek(0, os.SEEK_END) - 2000))
            return self.log.read().decode("utf-8", "replace")
        return ""

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait()
        self.close_pipes()

    def close(self) -> None:
        """Ask the worker to finish (stdin EOF); kill it if it does not."""
        if self.proc.stdin is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # leftovers of the group
        self.close_pipes()

    def close_pipes(self) -> None:
        for stream in (self.results, self.proc.stdin, self.log):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()


def _lost_record(item: WorkItem, elapsed: float, why: str, status: str) -> dict[str, Any]:
    stage = "timeout" if status == "timeout" else "worker"
    return failure_record(item, stage, why, status, elapsed)


@dataclass
class LocalExecutor:
    """``jobs`` long-lived worker processes on this machine."""

    jobs: int = 1
    clock: Callable[[], float] = time.monotonic
    hard_limit: Callable[[WorkItem], float] = hard_limit_s
    #: The worker's command line; the result descriptor's number is appended.
    worker_command: Sequence[str] = (sys.executable, "-m", "nsplan.bench")

    def __post_init__(self) -> None:
        if not 1 <= self.jobs <= 256:
            raise ConfigError(f"--jobs must lie in 1..256, got {self.jobs}")

    def run(self, items: Iterable[WorkItem], on_record: OnRecord) -> None:
        """Run items on the workers; kill and replace a worker whose item overruns."""
        queue = deque(items)
        workers: list[_Worker] = []
        sel = selectors.DefaultSelector()
        try:
            while queue or any(w.item is not None for w in workers):
                # Hand items to idle workers, starting workers as needed.
                while queue and (len(workers) < self.jobs or any(w.item is None for w in workers)):
                    idle = next((w for w in workers if w.item is None), None)
                    if idle is None:
                        idle = _Worker(self.worker_command)
                        workers.append(idle)
                        sel.register(idle.results, selectors.EVENT_READ, idle)
                    idle.send(queue.popleft(), self.clock())
                deadlines = [w.started + self.hard_limit(w.item) for w in workers if w.item]
                timeout = max(0.0, min(deadlines, default=0.0) - self.clock())
                for key, _ in sel.select(timeout=min(timeout, 1.0)):
                    worker: _Worker = key.data
                    self._collect(worker, workers, sel, on_record)
                now = self.clock()
                for worker in list(workers):
                    item = worker.item
                    if item is not None and now - worker.started > self.hard_limit(item):
                        on_record(
                            _lost_record(
                                item,
                                now - worker.started,
                                f"killed after {now - worker.started:.1f} s "
                                f"(limit {self.hard_limit(item):.1f} s)",
                                "timeout",
                            )
                        )
                        self._drop(worker, workers, sel, kill=True)
        finally:
            for worker in workers:
                with contextlib.suppress(Exception):
                    sel.unregister(worker.results)
                worker.kill() if worker.item is not None else worker.close()
            sel.close()

    def _collect(
        self, worker: _Worker, workers: list[_Worker], sel: Any, on_record: OnRecord
    ) -> None:
        item = worker.item
        if item is None:
            return
        elapsed = self.clock() - worker.started
        record = worker.read_record()
        if record is None:  # the worker died: record why, replace it
            code = worker.proc.wait()
            tail = worker.stderr_tail().strip().splitlines()
            reason = f"worker exited with code {code}" + (f": {tail[-1]}" if tail else "")
            on_record(_lost_record(item, elapsed, reason, "error"))
            self._drop(worker, workers, sel, kill=True)
            return
        # What the harness adds to the planner's own wall time: generating and parsing the
        # problem, validating the plan, and the round trip to the worker.
        record["harness_time_s"] = elapsed
        record["overhead_s"] = max(0.0, elapsed - float(record.get("planner_wall_s") or 0.0))
        worker.item = None
        on_record(record)

    @staticmethod
    def _drop(worker: _Worker, workers: list[_Worker], sel: Any, *, kill: bool) -> None:
        with contextlib.suppress(Exception):
            sel.unregister(worker.results)
        workers.remove(worker)
        worker.kill() if kill else worker.close()


def run_isolated(item_record: dict[str, Any]) -> dict[str, Any]:
    """Run one item in a fresh worker process under its wall-time limit (used on Dask)."""
    item = WorkItem.from_record(item_record)
    records: list[dict[str, Any]] = []
    LocalExecutor(1).run([item], records.append)
    return records[0]


#: Address schemes of a Dask scheduler that ``--scheduler`` takes.
_SCHEDULER_SCHEMES = ("tcp", "tls")


def check_scheduler_address(address: str) -> None:
    """Raise ConfigError unless ``address`` reads ``tcp://HOST:PORT`` (or ``tls://``).

    Checked when the executor is made, so a mistyped address is refused before a run
    folder is created, not when the first item is submitted.
    """
    from urllib.parse import urlsplit

    bad = ConfigError(f"--scheduler {address!r}: give a Dask scheduler address, tcp://HOST:PORT")
    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError:
        raise bad from None
    if parts.scheme not in _SCHEDULER_SCHEMES or not parts.hostname or not port:
        raise bad
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise bad


@dataclass
class DaskExecutor:
    """Submit items to a Dask distributed cluster at ``address`` (``tcp://HOST:PORT``)."""

    address: str

    def __post_init__(self) -> None:
        check_scheduler_address(self.address)

    def run(self, items: Iterable[WorkItem], on_record: OnRecord) -> None:
        """Submit every item; records arrive as the cluster finishes them."""
        try:
            from distributed import Client, as_completed
        except ImportError as exc:
            raise ConfigError(
                "--scheduler needs Dask: pip install 'nsplan[bench]' (dask, distributed)"
            ) from exc
        try:
            client = Client(self.address, timeout=30)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {self.address}: {exc}") from exc
        try:
            pending = {
                client.submit(run_isolated, item.to_record(), pure=False, key=f"nsplan-{i}"): item
                for i, item in enumerate(items)
            }
            for future in as_completed(pending):  # type: ignore[no-untyped-call]
                item = pending[future]
                try:
                    record = future.result()
                except Exception as exc:  # a lost Dask worker: record it, go on
                    record = _lost_record(item, 0.0, f"dask: {type(exc).__name__}: {exc}", "error")
                on_record(record)
        finally:
            client.close()  # type: ignore[no-untyped-call]
