"""What a Fast Downward driver run left behind, read once at the boundary: status, plans, stats.

Fast Downward has no machine-readable output, so its exit code becomes a ``Status``, its
plan files are read back, and its statistics are read from its log here, once, into
``PlanResult.stats``; nothing downstream reads the log. Shared by every planner that runs
the driver (``nsplan.planners.fast_downward``, ``nsplan.planners.fd_reuse``).
"""

from __future__ import annotations

import re
import signal
from pathlib import Path
from typing import TYPE_CHECKING

from nsplan.external.process import ProcessResult
from nsplan.planners.base import Budget, PlanResult, Status

if TYPE_CHECKING:
    from nsplan.model import Plan

__all__ = ["INPUT_ERROR_EXIT_CODES", "classify_exit", "driver_result", "parse_log", "read_plans"]

# Exit codes of the driver (driver/returncodes.py of Fast Downward).
_PLAN_FOUND = frozenset({0, 1, 2, 3})  # 1-3: a portfolio found a plan, then ran out
_PROVEN_UNSOLVABLE = frozenset({10, 11})
_INCOMPLETE = frozenset({12, 13})  # 13: unsolvable within a cost bound only: no proof
_OUT_OF_MEMORY = frozenset({20, 22})
_OUT_OF_TIME = frozenset({21, 23, 24})  # 24: some searches out of memory, the last of time
#: The planner rejected its input: the PDDL (31), a --search string (33), or a task the
#: chosen search does not support (34, e.g. conditional effects for a heuristic without
#: them). These map to ``Status.UNSUPPORTED``: the user's to fix, not a crash.
INPUT_ERROR_EXIT_CODES = frozenset({31, 33, 34})
_REJECTED_BY = {
    31: "the translator rejected the PDDL",
    33: "the search rejected its input or options",
    34: "the search configuration does not support this task",
}
_SIGXCPU_EXIT = 256 - signal.SIGXCPU  # the driver passes a child's signal on as -signum
_SIGKILL_EXIT = 256 - signal.SIGKILL

_STDERR_TAIL_LINES = 25


def driver_result(
    run: ProcessResult,
    budget: Budget,
    plans: list[tuple[float, Plan]],
    *,
    planner: str,
    config: str,
    optimal: bool,
    wall_time_s: float,
) -> PlanResult:
    """Turn a driver run and the plans it wrote into a ``PlanResult``.

    ``optimal``: a plan of this configuration is optimal. Anytime searches write
    ``sas_plan.1``, ``.2``, ... of decreasing cost: the cheapest is kept.
    """
    stats = parse_log(run.stdout)
    planner_time = stats.pop("planner_time_s", None)
    plan: Plan | None = None
    cost: float | None = None
    tail = ""
    if plans:
        # The cheapest plan; the latest among equals.
        cost, plan = min(reversed(plans), key=lambda cp: cp[0])
        status = Status.SOLVED_OPTIMAL if optimal else Status.SOLVED_SATISFICING
        message = "" if run.returncode == 0 else _describe_stop(run)
    else:
        status, message = classify_exit(run.returncode, run.timed_out, run.stdout + run.stderr)
        if status is Status.ERROR and budget.memory_mb is not None and _starved(run):
            status = Status.OUT_OF_MEMORY
            message = (
                f"memory limit too small: a Fast Downward component could not start within "
                f"{budget.memory_mb} MB (exit code {run.returncode})"
            )
        if status in (Status.ERROR, Status.UNSUPPORTED):
            tail = _tail(run.stderr) or _tail(run.stdout)
    return PlanResult(
        status,
        plan=plan,
        cost=cost,
        wall_time_s=wall_time_s,
        planner_time_s=planner_time,
        stats=stats,
        planner=planner,
        config=config,
        message=message,
        stderr_tail=tail,
        exit_code=run.returncode,
    )


def classify_exit(returncode: int | None, killed: bool, log: str = "") -> tuple[Status, str]:
    """Map a driver run that produced no plan onto a status and a one-line message.

    Only exit codes 10 (the translator proved the goal unreachable) and 11 (a complete
    search exhausted the state space) count as proofs of unsolvability. Input errors
    (``INPUT_ERROR_EXIT_CODES``) are ``UNSUPPORTED``; other codes 30-39 are crashes.
    """
    if killed:
        return Status.TIMEOUT, "wall-clock limit reached; nsplan stopped the planner"
    if returncode is None:
        return Status.ERROR, "the planner did not report an exit code"
    if returncode in _PROVEN_UNSOLVABLE:
        who = "translator" if returncode == 10 else "search"
        return Status.UNSOLVABLE, f"the {who} proved the task unsolvable (exit code {returncode})"
    if returncode in _INCOMPLETE:
        return (
            Status.UNSOLVED_INCOMPLETE,
            f"the search stopped without a plan but is incomplete (exit code {returncode})",
        )
    if returncode in _OUT_OF_MEMORY:
        return Status.OUT_OF_MEMORY, f"out of memory (exit code {returncode})"
    if returncode in _OUT_OF_TIME or returncode == _SIGXCPU_EXIT:
        return Status.TIMEOUT, f"out of time (exit code {returncode})"
    if returncode == 1 and "Unhandled exit codes: set()" in log:
        # The portfolio driver found no time left for even its first search.
        return Status.TIMEOUT, "the portfolio had no time left to run any search"
    if returncode in _PLAN_FOUND:
        return Status.ERROR, f"exit code {returncode} but no plan file was written"
    if returncode in INPUT_ERROR_EXIT_CODES:
        return Status.UNSUPPORTED, f"{_REJECTED_BY[returncode]} (exit code {returncode})"
    if 30 <= returncode <= 39:
        return Status.ERROR, f"the planner failed (exit code {returncode})"
    if returncode == _SIGKILL_EXIT or returncode == -signal.SIGKILL:
        return (
            Status.ERROR,
            "the planner was killed by SIGKILL (its hard CPU limit or the system's OOM killer)",
        )
    if returncode < 0 or returncode >= 128:
        signum = -returncode if returncode < 0 else 256 - returncode
        return Status.ERROR, f"the planner was killed by signal {signum}"
    return Status.ERROR, f"unexpected exit code {returncode}"


def _starved(run: ProcessResult) -> bool:
    """Tell whether a failed run shows a component that could not even get its memory.

    Under a tight limit Fast Downward's translator dies with a ``MemoryError`` before its
    own out-of-memory handling is set up (exit 30, not 20), and the dynamic loader cannot
    map the interpreter at all (exit 127, "failed to map segment").
    """
    log = run.stderr + run.stdout
    return "MemoryError" in log or "failed to map segment" in log


def _describe_stop(run: ProcessResult) -> str:
    if run.timed_out:
        return "wall-clock limit reached; kept the best plan found so far"
    return f"planner stopped with exit code {run.returncode}; kept the best plan found"


def _tail(text: str, lines: int = _STDERR_TAIL_LINES) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


# -- plans -------------------------------------------------------------------------------

_COST_LINE = re.compile(r"^; cost = (\d+(?:\.\d+)?) \((?:unit|general) cost\)\s*$", re.M)
_PLAN_FILE = re.compile(r"^sas_plan(?:\.(\d+))?$")


def read_plans(workdir: Path) -> list[tuple[float, Plan]]:
    """Read every complete plan file, in the order the planner wrote them.

    A plan file is complete when it ends with Fast Downward's ``; cost = N`` line; a file
    cut short by a kill lacks it and is ignored.
    """
    from nsplan.model import parse_plan

    found: list[tuple[int, Path]] = []
    for path in workdir.iterdir():
        m = _PLAN_FILE.match(path.name)
        if m:
            found.append((int(m.group(1) or 0), path))
    plans: list[tuple[float, Plan]] = []
    for _, path in sorted(found):
        text = path.read_text(encoding="utf-8", errors="replace")
        cost = _COST_LINE.search(text)
        if cost is None:
            continue
        plans.append((float(cost.group(1)), parse_plan(text)))
    return plans


# -- statistics from the log -------------------------------------------------------------

_PER_SEARCH = {
    "expanded": re.compile(r"\] Expanded (\d+) state\(s\)\."),
    "generated": re.compile(r"\] Generated (\d+) state\(s\)\."),
    "evaluated": re.compile(r"\] Evaluated (\d+) state\(s\)\."),
    "reopened": re.compile(r"\] Reopened (\d+) state\(s\)\."),
    "dead_ends": re.compile(r"\] Dead ends: (\d+) state\(s\)\."),
    "search_time_s": re.compile(r"\] Search time: ([\d.]+)s"),
}
_SEARCH_END = re.compile(r"\] Total time: ([\d.]+)s")
_PEAK_MEMORY = re.compile(r"^Peak memory: (\d+) KB")
_TRANSLATE_DONE = re.compile(r"^Done! \[([\d.]+)s CPU, ([\d.]+)s wall-clock\]")
_PLANNER_TIME = re.compile(r"Planner time: ([\d.]+)s")


def parse_log(log: str) -> dict[str, int | float]:
    """Read search statistics from a driver log, summed over the searches it ran.

    Within one search process the last figure wins (an iterated search ends with its
    cumulative statistics); figures of separate processes (portfolio components) add up.
    Missing figures are left out rather than guessed.
    """
    totals: dict[str, int | float] = {}
    current: dict[str, int | float] = {}

    def commit() -> None:
        for key, value in current.items():
            totals[key] = totals.get(key, 0) + value
        current.clear()

    searches = 0
    for line in log.splitlines():
        for key, pattern in _PER_SEARCH.items():
            m = pattern.search(line)
            if m:
                current[key] = float(m[1]) if key.endswith("_s") else int(m[1])
                break
        else:
            if m := _SEARCH_END.search(line):
                current["search_total_time_s"] = float(m.group(1))
                commit()
                searches += 1
            elif m := _PEAK_MEMORY.search(line):
                totals["peak_memory_kb"] = max(totals.get("peak_memory_kb", 0), int(m[1]))
            elif m := _TRANSLATE_DONE.search(line):
                totals["translate_time_s"] = float(m.group(2))
            elif m := _PLANNER_TIME.search(line):
                totals["planner_time_s"] = float(m.group(1))
    commit()
    if searches:
        totals["searches"] = searches
    return totals
