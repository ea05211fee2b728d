"""A sweep worker process: read work items as JSON lines, answer with one record line each.

``python -m nsplan.bench RESULT_FD`` reads items from stdin and writes records to
the file descriptor RESULT_FD, not to stdout: native libraries (llama.cpp, Fast Downward's
driver) may print on stdout, and a record stream must not be mixed with their output.
The parent (``nsplan.bench.executors``) owns the limits: it kills this process's group when
an item overruns its wall time, and this process sets its own address-space limit.
"""

from __future__ import annotations

import json
import os
import resource
import sys

from nsplan.bench.config import WorkItem
from nsplan.bench.work import WorkContext, run_item


def _limit_memory(memory_mb: int | None) -> None:
    if memory_mb is None:
        return
    limit = memory_mb * 1024 * 1024
    try:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ValueError, OSError):
        pass  # a limit above the hard limit: keep the hard one


def serve(result_fd: int) -> int:
    """Answer items until stdin closes; return the exit code."""
    ctx = WorkContext()
    limited: int | None = -1
    with os.fdopen(result_fd, "w", encoding="utf-8", closefd=True) as out:
        for line in sys.stdin:
            if not line.strip():
                continue
            item = WorkItem.from_record(json.loads(line))
            if item.memory_mb != limited:
                # The memory limit covers the worker; a worker serves one configuration.
                _limit_memory(item.memory_mb)
                limited = item.memory_mb
            record = run_item(item, ctx)
            out.write(json.dumps(record, sort_keys=True) + "\n")
            out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(serve(int(sys.argv[1])))
