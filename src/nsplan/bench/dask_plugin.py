"""What runs on a Dask worker: the plugin that keeps nsplan worker processes, and the task.

Imported on the Dask workers (and by ``DaskExecutor.run``), never by ``nsplan.bench``
itself, so that nsplan imports without the Dask extra.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from distributed import Worker, WorkerPlugin, get_worker

from nsplan.bench.config import WorkItem
from nsplan.bench.executors import WORKER_COMMAND, WorkerPool, lost_record

__all__ = ["NsplanWorkerPlugin", "run_on_dask_worker"]


class NsplanWorkerPlugin(WorkerPlugin):
    """Keep a pool of nsplan worker processes on a Dask worker for as long as it lives."""

    idempotent = True

    def __init__(self, command: Sequence[str] | None = None) -> None:
        #: None: ``python -m nsplan.bench`` in the Dask worker's own interpreter.
        self.command = tuple(command) if command is not None else None
        self.pool: WorkerPool | None = None

    def setup(self, worker: Worker) -> None:
        """Start one process per worker thread now, so that no item waits for its start-up.

        A process takes about 0.4 s to start (Python and nsplan's imports); started here,
        that happens while the cluster sets up, not inside the first items' timings.
        """
        self.pool = WorkerPool(self.command or WORKER_COMMAND)
        self.pool.start(worker.state.nthreads)

    def teardown(self, worker: Worker) -> None:
        """Stop the pool's processes: the Dask worker closes, or the plugin is removed."""
        if self.pool is not None:
            self.pool.close()


def run_on_dask_worker(name: str, item_record: dict[str, Any], limit_s: float) -> dict[str, Any]:
    """Run one item on the pool of this Dask worker's plugin ``name`` (DaskExecutor's task)."""
    item = WorkItem.from_record(item_record)
    plugin = get_worker().plugins.get(name)
    if not isinstance(plugin, NsplanWorkerPlugin) or plugin.pool is None:
        return lost_record(item, 0.0, f"this Dask worker has no {name!r} plugin", "error")
    return plugin.pool.run(item, limit_s)
