"""Run a sweep on a Dask cluster, on nsplan worker processes that stay alive between items.

``DaskExecutor(address)`` registers a worker plugin on the cluster
(``nsplan.bench.dask_plugin``) that keeps a ``WorkerPool`` on every Dask worker, one
``python -m nsplan.bench`` process per worker thread, and submits each item as a task that
runs it on that pool: the same records, limits and isolation as ``LocalExecutor``, and a
process loads the model and parses each domain once, not once per item. Dask owns
scheduling, retries of lost workers and scale-out; nsplan owns only the item.

Registering is idempotent, so a second sweep on the same cluster finds the plugin and its
processes alive. A plugin is named after the command it starts (``nsplan`` for the
default), so that a sweep asking for another command gets its own processes rather than
silently reusing someone else's.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from nsplan.bench.config import WorkItem
from nsplan.bench.executors import OnRecord, hard_limit_s, lost_record
from nsplan.errors import ConfigError

__all__ = ["PLUGIN_NAME", "DaskExecutor", "check_scheduler_address", "plugin_name"]

#: The name of the worker plugin that runs the default worker command.
PLUGIN_NAME = "nsplan"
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


def plugin_name(command: Sequence[str] | None) -> str:
    """Return the name of the worker plugin that starts ``command`` (None: the default)."""
    if command is None:
        return PLUGIN_NAME
    digest = hashlib.sha256(json.dumps(list(command)).encode()).hexdigest()[:12]
    return f"{PLUGIN_NAME}-{digest}"


@dataclass
class DaskExecutor:
    """Submit items to a Dask distributed cluster at ``address`` (``tcp://HOST:PORT``)."""

    address: str
    hard_limit: Callable[[WorkItem], float] = hard_limit_s
    #: The worker's command line on the Dask workers; None: each Dask worker's own
    #: ``python -m nsplan.bench`` (its interpreter, which need not be this one's path).
    worker_command: Sequence[str] | None = None

    def __post_init__(self) -> None:
        check_scheduler_address(self.address)

    def run(self, items: Iterable[WorkItem], on_record: OnRecord) -> None:
        """Submit every item; records arrive as the cluster finishes them."""
        try:
            from distributed import Client, as_completed

            from nsplan.bench.dask_plugin import NsplanWorkerPlugin, run_on_dask_worker
        except ImportError as exc:
            raise ConfigError(
                "--scheduler needs Dask: pip install 'nsplan[bench]' (dask, distributed)"
            ) from exc
        try:
            client = Client(self.address, timeout=30)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {self.address}: {exc}") from exc
        try:
            name = plugin_name(self.worker_command)
            try:
                client.register_plugin(NsplanWorkerPlugin(self.worker_command), name=name)
            except Exception as exc:  # a worker's setup failed: its error, re-raised here
                raise ConfigError(
                    f"the Dask workers could not start nsplan worker processes: {exc}"
                ) from exc
            pending = {
                client.submit(
                    run_on_dask_worker, name, item.to_record(), self.hard_limit(item), pure=False
                ): item
                for item in items
            }
            for future in as_completed(pending):  # type: ignore[no-untyped-call]
                item = pending[future]
                try:
                    record = future.result()
                except Exception as exc:  # a lost Dask worker: record it, go on
                    record = lost_record(item, 0.0, f"dask: {type(exc).__name__}: {exc}", "error")
                on_record(record)
        finally:
            client.close()  # type: ignore[no-untyped-call]
