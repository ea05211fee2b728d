"""Where work items run: worker processes that stay alive, on this machine or on Dask workers.

Every item runs in a long-lived ``python -m nsplan.bench`` process, so that a runaway
problem can be killed (its whole process group: a Fast Downward search included) without
taking the sweep down, a crash of native code is a recorded failure of that item, and a
worker loads the model and parses each domain once, not once per item.

* ``WorkerPool`` is the one place an item meets a worker process: it sends the item, waits
  for the record until the item's hard limit, kills and replaces a worker that overruns or
  dies, and adds the harness's timings to the record.
* ``LocalExecutor(jobs)`` runs items on a pool of ``jobs`` workers on this machine.
* ``DaskExecutor(address)`` (``nsplan.bench.dask``) runs them on a Dask cluster, on a pool
  that a worker plugin keeps on every Dask worker between items and sweeps.

The hard wall-time limit of an item is its ``time_limit_s`` (which its planner's budget
honours by itself) plus a grace period, after which the worker is killed and the item is
recorded as a timeout.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import IO, Any, Protocol

from nsplan.bench.config import WorkItem
from nsplan.bench.work import failure_record
from nsplan.errors import ConfigError
from nsplan.external.process import child_setup

__all__ = [
    "WORKER_COMMAND",
    "Executor",
    "LocalExecutor",
    "OnRecord",
    "WorkerPool",
    "hard_limit_s",
    "lost_record",
]

OnRecord = Callable[[dict[str, Any]], None]

#: Extra wall time an item gets past its planner's own limit before its worker is killed.
GRACE_S = 10.0
#: Wall time of an item with no time limit before its worker is killed anyway (a day).
NO_LIMIT_S = 86_400.0
#: The worker's command line in this interpreter; the result descriptor's number is appended.
WORKER_COMMAND: tuple[str, ...] = (sys.executable, "-m", "nsplan.bench")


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


def lost_record(item: WorkItem, elapsed: float, why: str, status: str) -> dict[str, Any]:
    """Return the record of an item whose worker overran (``timeout``) or was lost."""
    stage = "timeout" if status == "timeout" else "worker"
    return failure_record(item, stage, why, status, elapsed)


def _closed_record(item: WorkItem) -> dict[str, Any]:
    return lost_record(item, 0.0, "the worker pool is closed", "error")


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

    def send(self, item: WorkItem) -> bool:
        """Hand the worker an item; False when it is gone (its stdin is closed)."""
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(json.dumps(item.to_record()) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            return False
        return True

    def wait_readable(self, deadline: float, clock: Callable[[], float]) -> bool:
        """Wait until a record (or end-of-file) can be read; False at ``deadline``."""
        while (remaining := deadline - clock()) > 0:
            if select.select([self.results], [], [], min(remaining, NO_LIMIT_S))[0]:
                return True
        return False

    def read_record(self) -> dict[str, Any] | None:
        """Read one record line; None when the worker died (EOF)."""
        line = self.results.readline()
        if not line.endswith("\n"):
            return None
        record: dict[str, Any] = json.loads(line)
        return record

    def exit_reason(self) -> str:
        """Reap a worker whose records ended and say why it stopped."""
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # it closed its records but lives on
            self.signal_group()
            code = self.proc.wait()
        tail = ""
        with contextlib.suppress(OSError, ValueError):
            self.log.seek(max(0, self.log.seek(0, os.SEEK_END) - 2000))
            tail = self.log.read().decode("utf-8", "replace")
        lines = tail.strip().splitlines()
        return f"worker exited with code {code}" + (f": {lines[-1]}" if lines else "")

    def signal_group(self) -> None:
        """SIGKILL the worker's process group (not reaped yet, so the group id is its own)."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)

    def end_input(self) -> None:
        """Close the worker's stdin: an idle worker then finishes by itself."""
        if self.proc.stdin is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()

    def kill(self) -> None:
        self.signal_group()
        self.proc.wait()
        self._close_pipes()

    def close(self) -> None:
        """Ask the worker to finish (stdin EOF); kill it if it does not."""
        self.end_input()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.signal_group()
            self.proc.wait()
        self.signal_group()  # leftovers of the group, before its id can be reused
        self._close_pipes()

    def _close_pipes(self) -> None:
        for stream in (self.results, self.proc.stdin, self.log):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()


class WorkerPool:
    """Worker processes that stay alive between items, each running one item at a time.

    Callers bound the concurrency (a thread per worker: ``LocalExecutor``'s threads, a Dask
    worker's threads), so ``run`` takes an idle worker or starts one, never waits for one.
    Safe to use from several threads.
    """

    def __init__(
        self, command: Sequence[str] = WORKER_COMMAND, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self._command = tuple(command)
        self._clock = clock
        self._lock = threading.Lock()
        self._idle: list[_Worker] = []
        self._busy: set[_Worker] = set()
        self._closed = False
        #: Worker processes started so far (a replaced worker counts again).
        self.started = 0
        # Linux's parent-death signal follows the *thread* that started a child: start every
        # worker from one thread that lives as long as the pool, so that no worker dies with
        # a short-lived caller thread (Dask's task threads may come and go).
        self._spawner = ThreadPoolExecutor(1, thread_name_prefix="nsplan-spawn")

    def start(self, count: int) -> None:
        """Start ``count`` idle workers now, so that the first items do not wait for them."""
        for _ in range(count):
            worker = self._spawn()
            with self._lock:
                if not self._closed:
                    self._idle.append(worker)
                    continue
            worker.kill()

    def pids(self) -> list[int]:
        """Return the process ids of the live workers, sorted."""
        with self._lock:
            return sorted(w.proc.pid for w in (*self._idle, *self._busy))

    def run(self, item: WorkItem, limit_s: float) -> dict[str, Any]:
        """Run ``item`` on an idle worker, killed at ``limit_s`` seconds; return its record.

        A worker that overruns is killed (its whole group) and one that dies is reaped;
        either way the record says so and the next item gets a new worker.
        """
        with self._lock:
            if self._closed:
                return _closed_record(item)
            worker = self._idle.pop() if self._idle else None
        try:
            worker = worker or self._spawn()
        except RuntimeError:  # the pool closed meanwhile: its spawner takes no more work
            return _closed_record(item)
        with self._lock:
            self._busy.add(worker)
            if self._closed:  # closed while it started: it gets the treatment of the busy
                worker.signal_group()
        keep = False
        try:
            record, keep = self._run_on(worker, item, limit_s)
        finally:
            with self._lock:
                self._busy.discard(worker)
                keep = keep and not self._closed
                if keep:
                    self._idle.append(worker)
            if not keep:
                worker.kill()
        return record

    def _spawn(self) -> _Worker:
        with self._lock:
            self.started += 1
        return self._spawner.submit(_Worker, self._command).result()

    def _run_on(
        self, worker: _Worker, item: WorkItem, limit_s: float
    ) -> tuple[dict[str, Any], bool]:
        """Return the item's record and whether the worker may take another item."""
        start = self._clock()
        sent = worker.send(item)
        if sent and not worker.wait_readable(start + limit_s, self._clock):
            elapsed = self._clock() - start
            why = f"killed after {elapsed:.1f} s (limit {limit_s:.1f} s)"
            return lost_record(item, elapsed, why, "timeout"), False
        record = worker.read_record() if sent else None
        elapsed = self._clock() - start
        if record is None:
            return lost_record(item, elapsed, worker.exit_reason(), "error"), False
        # What the harness adds to the planner's own wall time: generating and parsing the
        # problem, validating the plan, and the round trip to the worker.
        record["harness_time_s"] = elapsed
        record["overhead_s"] = max(0.0, elapsed - float(record.get("planner_wall_s") or 0.0))
        return record, True

    def close(self) -> None:
        """Stop every worker: idle ones finish (stdin closed), busy ones are killed.

        A busy worker's thread reaps it and returns a lost record; idle workers are asked
        to finish all at once, then waited for.
        """
        with self._lock:
            self._closed = True
            idle, self._idle = self._idle, []
            for worker in self._busy:
                worker.signal_group()
        for worker in idle:
            worker.end_input()
        for worker in idle:
            worker.close()
        self._spawner.shutdown(wait=False)


@dataclass
class LocalExecutor:
    """``jobs`` long-lived worker processes on this machine."""

    jobs: int = 1
    clock: Callable[[], float] = time.monotonic
    hard_limit: Callable[[WorkItem], float] = hard_limit_s
    #: The worker's command line; the result descriptor's number is appended.
    worker_command: Sequence[str] = WORKER_COMMAND

    def __post_init__(self) -> None:
        if not 1 <= self.jobs <= 256:
            raise ConfigError(f"--jobs must lie in 1..256, got {self.jobs}")

    def run(self, items: Iterable[WorkItem], on_record: OnRecord) -> None:
        """Run items on the workers, one thread waiting on each; report in completion order."""
        pool = WorkerPool(self.worker_command, self.clock)
        threads = ThreadPoolExecutor(self.jobs, thread_name_prefix="nsplan-item")
        try:
            futures = [threads.submit(pool.run, item, self.hard_limit(item)) for item in items]
            for future in as_completed(futures):
                on_record(future.result())
        finally:
            threads.shutdown(wait=False, cancel_futures=True)
            pool.close()  # busy workers are killed, so their threads return at once
            threads.shutdown(wait=True)
