"""Run a sweep into a run directory, skipping what its records already hold.

Resuming is the same command again: items whose key is in RUNDIR/results.jsonl are not run
again, so a crash or Ctrl-C loses nothing already recorded, and a superset of items (more
problems, sizes or methods under the same item configuration) extends the run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.bench.config import BenchConfig, WorkItem
from nsplan.bench.executors import Executor
from nsplan.bench.records import RecordStore

__all__ = ["Progress", "SweepSummary", "run_sweep"]


@dataclass(frozen=True, slots=True)
class Progress:
    """What a progress display shows after each record."""

    done: int
    total: int
    succeeded: int
    skipped: int
    record: dict[str, Any] | None


@dataclass(frozen=True, slots=True)
class SweepSummary:
    """The outcome of one ``run_sweep`` call."""

    total: int
    skipped: int
    ran: int
    succeeded: int
    repaired_torn_line: bool

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "total": self.total,
            "skipped": self.skipped,
            "ran": self.ran,
            "succeeded": self.succeeded,
            "repaired_torn_line": self.repaired_torn_line,
        }


def pending_items(config: BenchConfig, store: RecordStore) -> list[WorkItem]:
    """Return the items of ``config`` that ``store`` does not hold yet, in sweep order."""
    return [item for item in config.items() if item.key not in store.done]


def run_sweep(
    config: BenchConfig,
    run_dir: Path,
    executor: Executor,
    on_progress: Callable[[Progress], None] | None = None,
) -> SweepSummary:
    """Run every pending item of ``config``, appending each record as it finishes."""
    store = RecordStore(run_dir, config.to_record())
    total = len(config.items())
    todo = pending_items(config, store)
    skipped = total - len(todo)
    wanted = {item.key for item in todo}
    succeeded = sum(1 for r in store if r.get("success"))
    ran = 0

    def on_record(record: dict[str, Any]) -> None:
        nonlocal ran, succeeded
        if record["key"] not in wanted or record["key"] in store.done:
            return  # never two records for one key
        store.append(record)
        ran += 1
        succeeded += bool(record.get("success"))
        if on_progress is not None:
            on_progress(Progress(skipped + ran, total, succeeded, skipped, record))

    if on_progress is not None:
        on_progress(Progress(skipped, total, succeeded, skipped, None))
    executor.run(todo, on_record)
    return SweepSummary(total, skipped, ran, succeeded, store.repaired)
