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

Fast Downward has no machine-readable output, so its statistics are read from its log
(``nsplan.planners.fd_output``), once, at the boundary, into ``PlanResult.stats``; nothing
downstream reads the log.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.external.process import ProcessResult, Workspace
from nsplan.planners.base import Budget, PlanResult
from nsplan.planners.fd_output import (
    INPUT_ERROR_EXIT_CODES,
    classify_exit,
    driver_result,
    parse_log,
    read_plans,
)
from nsplan.planners.locate import locate_fast_downward

if TYPE_CHECKING:
    from nsplan.model import Task

__all__ = [
    "CONFIGS",
    "DEFAULT_ALIAS",
    "INPUT_ERROR_EXIT_CODES",
    "MIN_MEMORY_MB",
    "FDConfig",
    "FastDownward",
    "classify_exit",
    "parse_log",
]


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
        self.check_budget(budget)
        return self.solve_pddl(task, budget, self._clock())

    def solve_pddl(self, task: Task, budget: Budget, start: float) -> PlanResult:
        """Translate and search ``task`` in a fresh workspace; wall time counts from ``start``.

        ``solve`` without the budget check: for a caller that already checked its budget
        and hands on what is left of it.
        """
        domain_text, problem_text = task.domain_pddl, task.problem_pddl()
        with self.workspace() as ws:
            ws.write("domain.pddl", domain_text)
            ws.write("problem.pddl", problem_text)
            return self.run_in(ws, ("domain.pddl", "problem.pddl"), budget, start)

    def workspace(self) -> Workspace:
        """Return a fresh workspace for one call, where this planner's temp dirs go."""
        return Workspace(prefix="nsplan-fd-", root=self._workdir_root)

    def run_in(
        self, ws: Workspace, inputs: Sequence[str], budget: Budget, start: float
    ) -> PlanResult:
        """Run the driver in ``ws`` on ``inputs`` and read its result.

        ``inputs`` are the domain and problem files, or one translated task (a ``.sas``
        file: the driver then runs the search alone). ``budget`` is the time left for this
        run; ``start`` is the clock reading the result's wall time counts from.
        """
        # The budget is wall time: nsplan's deadline enforces it; the driver's own CPU
        # limit (see _driver_time_limit) is a backstop.
        run = ws.run(self._command(budget, inputs), timeout_s=budget.time_s, env=self._environ)
        return self.result_of(run, budget, ws.path, start)

    def translate_in(
        self, ws: Workspace, budget: Budget, options: Sequence[str] = ()
    ) -> ProcessResult:
        """Run the translator alone on ``ws``'s domain and problem files into ``output.sas``.

        ``options`` go to the translator (``--keep-unimportant-variables``).
        """
        cmd = self._limits(budget, portfolio=False)
        cmd += ["--translate", "--sas-file", "output.sas", "domain.pddl", "problem.pddl"]
        if options:
            cmd += ["--translate-options", *options]
        return ws.run(cmd, timeout_s=budget.time_s, env=self._environ)

    def result_of(
        self, run: ProcessResult, budget: Budget, workdir: Path, start: float
    ) -> PlanResult:
        """Return the result of a driver ``run`` whose plan files are in ``workdir``."""
        return driver_result(
            run,
            budget,
            read_plans(workdir),
            planner=self.name,
            config=self.config.name,
            optimal=self.config.optimal,
            wall_time_s=self._clock() - start,
        )

    @property
    def clock(self) -> Callable[[], float]:
        """Return the clock this planner measures wall time with."""
        return self._clock

    def check_budget(self, budget: Budget) -> None:
        """Refuse a budget this configuration cannot run under (``ConfigError``)."""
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

    def _limits(self, budget: Budget, *, portfolio: bool) -> list[str]:
        cmd = [self._python, str(self.driver)]
        if budget.time_s is not None:
            cmd += ["--overall-time-limit", f"{_driver_time_limit(budget.time_s, portfolio)}s"]
        if budget.memory_mb is not None:
            cmd += ["--overall-memory-limit", f"{budget.memory_mb}M"]
        return cmd

    def _command(self, budget: Budget, inputs: Sequence[str]) -> list[str]:
        cmd = self._limits(budget, portfolio=self.config.portfolio)
        cmd += ["--plan-file", "sas_plan", "--sas-file", "output.sas"]
        if self.config.driver_args[0] == "--alias":
            return cmd + list(self.config.driver_args) + list(inputs)
        # A free-form search: the input files come before the search options.
        return cmd + list(inputs) + list(self.config.driver_args)


def _driver_time_limit(time_s: float, portfolio: bool) -> int:
    """Return the whole-second CPU limit to hand the driver for a wall budget of ``time_s``.

    The driver rounds each component's remaining time *down* to whole seconds, so a 1 s
    limit leaves the translator 0 s and kills it at once. A single search therefore gets
    one second more than the budget: nsplan's own wall-clock deadline is what enforces the
    budget, and the CPU limit is a backstop. A portfolio gets the budget itself, rounded up,
    since it divides that among its searches.
    """
    return math.ceil(time_s) + (0 if portfolio else 1)
