"""Fast Downward as an nsplan planner: one driver process per call, in its own temp dir.

Fast Downward (GPL) runs as a separate process through its own driver script, never linked
in, by nsplan's one process runner (``nsplan.external.process``). Each call writes
``domain.pddl`` and ``problem.pddl`` into a fresh temporary directory, runs the driver there
(so the translator's ``output.sas`` and the ``sas_plan*`` files of concurrent calls cannot
collide), reads the plan back and removes the directory; the runner kills the driver's whole
process group (translator and search included) on every way out, and also if nsplan dies.

Limits: the budget's time is wall-clock time and nsplan's deadline enforces it exactly (so
even ``Budget(0.001)`` is honoured: a timeout). The driver also gets an
``--overall-time-limit`` (whole CPU seconds, rounded up; it needs one for portfolios) as a
backstop, and the memory limit as ``--overall-memory-limit``.

Failures of the planner process (crashes, input errors reported by Fast Downward) come back
as a status (``UNSUPPORTED`` for input Fast Downward rejects, ``ERROR`` otherwise) carrying
the tail of its stderr, so a batch run records them and goes on; only a missing driver raises
(``PlannerNotFoundError``), since then nothing was run at all.

Fast Downward has no machine-readable output, so its statistics are read from its log here,
once, at the boundary, into ``PlanResult.stats``; nothing downstream reads the log.
"""

from __future__ import annotations

import math
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.external.process import ProcessResult, Workspace
from nsplan.planners.base import Budget, PlanResult, Status
from nsplan.planners.locate import locate_fast_downward

if TYPE_CHECKING:
    from nsplan.model import Plan, Task


@dataclass(frozen=True, slots=True)
class FDConfig:
    """A named Fast Downward configuration and what its results mean.

    ``optimal``: a plan it returns is optimal. ``portfolio``: the driver splits the time
    limit among several searches, so it needs a limit of at least ``min_time_s`` (the driver
    rounds each share down to whole seconds, and a share of 0 s runs nothing).
    """

    name: str
    driver_args: tuple[str, ...]
    optimal: bool = False
    portfolio: bool = False
    min_time_s: float | None = None


def _alias(
    name: str, optimal: bool = False, portfolio: bool = False, min_time_s: float | None = None
) -> FDConfig:
    return FDConfig(name, ("--alias", name), optimal, portfolio, min_time_s)


#: Explicit registry of the named configurations nsplan knows the meaning of.
CONFIGS: dict[str, FDConfig] = {
    c.name: c
    for c in (
        _alias("lama-first"),
        _alias("lama"),
        _alias("seq-sat-lama-2011"),
        _alias("seq-opt-lmcut", optimal=True),
        _alias("seq-opt-bjolp", optimal=True),
        # The first of its four searches gets 175/1631 of the remaining time, rounded down
        # to whole seconds: it needs 10 s left after translation and the driver's own
        # rounding, hence 12 s overall. With less, the portfolio runs no search at all.
        _alias("seq-opt-fdss-1", optimal=True, portfolio=True, min_time_s=12.0),
    )
}

DEFAULT_ALIAS = "lama-first"

#: The smallest memory limit (MiB) under which Fast Downward can start at all: its
#: translator is a Python process that needs about 28 MiB of address space before reading a
#: byte of PDDL (measured with up-fast-downward 1.0.0 on Python 3.11). Below this every run
#: would fail, so the limit is refused up front instead.
MIN_MEMORY_MB = 32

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


class FastDownward:
    """Run Fast Downward on a task with a named configuration or a free-form search.

    ``driver`` overrides where ``fast-downward.py`` is (see ``locate_fast_downward``);
    ``python`` is the interpreter that runs it; ``workdir_root`` is where the per-call
    temporary directories go (default: the system temp dir); ``clock`` measures wall time;
    ``environ`` is the environment the driver sees. ``optimal`` declares that a free-form
    ``search`` is optimal (nsplan cannot tell from the string).
    """

    name = "fd"

    def __init__(
        self,
        alias: str | None = None,
        search: str | None = None,
        *,
        optimal: bool = False,
        driver: str | os.PathLike[str] | None = None,
        python: str = sys.executable,
        workdir_root: str | os.PathLike[str] | None = None,
        clock: Callable[[], float] = time.perf_counter,
        environ: Mapping[str, str] | None = None,
    ) -> None:
        if alias is not None and search is not None:
            raise ConfigError("give either a Fast Downward alias or a --search string, not both")
        if search is not None:
            if not search.strip():
                raise ConfigError("the Fast Downward --search string is empty")
            self.config = FDConfig(f"search:{search}", ("--search", search), optimal=optimal)
        else:
            alias = alias or DEFAULT_ALIAS
            if alias not in CONFIGS:
                known = ", ".join(sorted(CONFIGS))
                raise ConfigError(f"unknown Fast Downward alias {alias!r}; known: {known}")
            self.config = CONFIGS[alias]
        self._environ = dict(os.environ if environ is None else environ)
        self.driver = locate_fast_downward(driver, self._environ)
        self._python = python
        self._workdir_root = Path(workdir_root) if workdir_root is not None else None
        self._clock = clock

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Solve ``task`` within ``budget``; planner-side failures become a status."""
        self._check_budget(budget)
        start = self._clock()
        domain_text, problem_text = task.domain_pddl, task.problem_pddl()
        with Workspace(prefix="nsplan-fd-", root=self._workdir_root) as ws:
            ws.write("domain.pddl", domain_text)
            ws.write("problem.pddl", problem_text)
            # The budget is wall time: nsplan's deadline enforces it; the driver's own CPU
            # limit (see _driver_time_limit) is a backstop.
            run = ws.run(self._command(budget), timeout_s=budget.time_s, env=self._environ)
            plans = _read_plans(ws.path)
        return self._result(run, budget, plans, wall_time_s=self._clock() - start)

    def _check_budget(self, budget: Budget) -> None:
        cfg = self.config
        if budget.memory_mb is not None and budget.memory_mb < MIN_MEMORY_MB:
            raise ConfigError(
                f"memory limit too small: Fast Downward needs at least {MIN_MEMORY_MB} MB to "
                f"start; got {budget.memory_mb} MB"
            )
        if cfg.portfolio and (budget.time_s is None or budget.time_s < (cfg.min_time_s or 0)):
            raise ConfigError(
                f"the portfolio {cfg.name} needs a time limit of at least {cfg.min_time_s:g} s "
                f"(it divides the limit among its searches); got {budget.time_s}"
            )

    def _command(self, budget: Budget) -> list[str]:
        cmd = [self._python, str(self.driver)]
        if budget.time_s is not None:
            cmd += ["--overall-time-limit", f"{_driver_time_limit(budget.time_s, self.config)}s"]
        if budget.memory_mb is not None:
            cmd += ["--overall-memory-limit", f"{budget.memory_mb}M"]
        cmd += ["--plan-file", "sas_plan", "--sas-file", "output.sas"]
        if self.config.driver_args[0] == "--alias":
            return cmd + list(self.config.driver_args) + ["domain.pddl", "problem.pddl"]
        # A free-form search: the PDDL files come before the search options.
        return cmd + ["domain.pddl", "problem.pddl"] + list(self.config.driver_args)

    def _result(
        self,
        run: ProcessResult,
        budget: Budget,
        plans: list[tuple[float, Plan]],
        wall_time_s: float,
    ) -> PlanResult:
        stats = parse_log(run.stdout)
        planner_time = stats.pop("planner_time_s", None)
        plan: Plan | None = None
        cost: float | None = None
        tail = ""
        if plans:
            # Anytime searches write sas_plan.1, .2, ... of decreasing cost: keep the cheapest
            # (the latest among equals).
            cost, plan = min(reversed(plans), key=lambda cp: cp[0])
            status = Status.SOLVED_OPTIMAL if self.config.optimal else Status.SOLVED_SATISFICING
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
            planner=self.name,
            config=self.config.name,
            message=message,
            stderr_tail=tail,
            exit_code=run.returncode,
        )


def _driver_time_limit(time_s: float, config: FDConfig) -> int:
    """Return the whole-second CPU limit to hand the driver for a wall budget of ``time_s``.

    The driver rounds each component's remaining time *down* to whole seconds, so a 1 s
    limit leaves the translator 0 s and kills it at once. A single search therefore gets
    one second more than the budget: nsplan's own wall-clock deadline is what enforces the
    budget, and the CPU limit is a backstop. A portfolio gets the budget itself, rounded up,
    since it divides that among its searches.
    """
    return math.ceil(time_s) + (0 if config.portfolio else 1)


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


def _read_plans(workdir: Path) -> list[tuple[float, Plan]]:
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
