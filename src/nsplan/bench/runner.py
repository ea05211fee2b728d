"""Run a sweep into a run directory, skipping what its records already hold.

Resuming is the same command again: items whose key is in RUNDIR/results.jsonl are not run
again, so a crash or Ctrl-C loses nothing already recorded, and a superset of items (more
problems, sizes or methods under the same item configuration) extends the run.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.bench.config import BenchConfig, WorkItem
from nsplan.bench.executors import Executor
from nsplan.bench.problems import DistinctCount, distinct_problems
from nsplan.bench.records import RecordStore
from nsplan.errors import ConfigError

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
    #: Runs of the methods that plan with the model, and their pure successes (all records).
    model_runs: int = 0
    pure_succeeded: int = 0
    distinct: tuple[DistinctCount, ...] = ()

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "total": self.total,
            "skipped": self.skipped,
            "ran": self.ran,
            "succeeded": self.succeeded,
            "repaired_torn_line": self.repaired_torn_line,
            "model_runs": self.model_runs,
            "pure_succeeded": self.pure_succeeded,
            "distinct_problems": [d.to_record() for d in self.distinct],
        }


def pending_items(items: Sequence[WorkItem], store: RecordStore) -> list[WorkItem]:
    """Return the ``items`` that ``store`` does not hold yet, in sweep order.

    A recorded item counts as done only if it ran with the parameters its label means now:
    a label names what differs from the registry's defaults, so records made under other
    defaults (an older nsplan) would be mixed with new ones under one label. They are
    refused with the way out, never silently kept (one record per label is compared).
    """
    by_key = {str(r["key"]): r for r in store}
    checked: set[str] = set()
    for item in items:
        record = by_key.get(item.key)
        if record is None or item.method.label in checked:
            continue
        checked.add(item.method.label)
        resolved = item.method
        recorded = record.get("method_params")
        if (recorded is None and resolved.plans_with_model) or (
            recorded is not None and recorded != dict(resolved.params)
        ):
            raise ConfigError(
                f"{store.path}: the records of method {item.method.label!r} were made with "
                "other parameters than the label means now (the defaults changed: the model "
                "methods now default to the paper's configuration): use another --out "
                "directory"
            )
    return [item for item in items if item.key not in store.done]


def run_sweep(
    config: BenchConfig,
    run_dir: Path,
    executor: Executor,
    on_progress: Callable[[Progress], None] | None = None,
    distinct: Sequence[DistinctCount] | None = None,
) -> SweepSummary:
    """Run every pending item of ``config``, appending each record as it finishes.

    ``distinct`` is ``distinct_problems(config)`` when the caller has it already (it is
    written into RUNDIR/run.json).
    """
    counts = tuple(distinct) if distinct is not None else distinct_problems(config)
    run_config = config.to_record() | {"distinct_problems": [d.to_record() for d in counts]}
    store = RecordStore(run_dir, run_config)
    items = config.items()
    total = len(items)
    todo = pending_items(items, store)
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
    model = [r for r in store if r.get("plans_with_model")]
    pure = sum(1 for r in model if r.get("pure_success") is True)
    return SweepSummary(total, skipped, ran, succeeded, store.repaired, len(model), pure, counts)
