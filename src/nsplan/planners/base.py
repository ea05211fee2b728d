"""The one planner interface: a budget goes in, a ``PlanResult`` with a status comes out.

Every planner in nsplan (Fast Downward, the reference searches, the language-model planners)
has the same ``solve(task, budget) -> PlanResult`` signature, so callers such as the
subgoal planner and the benchmark harness never branch on the planner type. A planner
reports failures it understands (unsolvable, out of time or memory, a crash of the planner
process) as a status, not as an exception: a batch run records them like any other outcome.
Exceptions are kept for the cases where no planning was attempted at all (a bad option,
a missing binary).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from nsplan.errors import ConfigError

if TYPE_CHECKING:
    from nsplan.model import Plan, Task


class Status(enum.Enum):
    """How a planner call ended.

    ``UNSOLVABLE`` means the planner *proved* that no plan exists. A planner that stopped
    without a plan for any other reason (an incomplete search that ran dry, a time or memory
    limit) reports ``UNSOLVED_INCOMPLETE``, ``TIMEOUT`` or ``OUT_OF_MEMORY`` instead, so that
    giving up is never mistaken for a proof.
    """

    SOLVED_OPTIMAL = "solved-optimal"
    SOLVED_SATISFICING = "solved-satisficing"
    UNSOLVABLE = "unsolvable-proven"
    UNSOLVED_INCOMPLETE = "unsolved-incomplete"
    TIMEOUT = "timeout"
    OUT_OF_MEMORY = "out-of-memory"
    #: The planner rejected the input (a PDDL feature or task it cannot take); no search ran.
    UNSUPPORTED = "unsupported"
    ERROR = "error"

    @property
    def solved(self) -> bool:
        """Tell whether this status comes with a plan."""
        return self in (Status.SOLVED_OPTIMAL, Status.SOLVED_SATISFICING)


#: The largest finite time limit (about 31.7 years); ``inf`` means no limit.
MAX_TIME_S = 1e9
#: The largest memory limit, 1 EiB: larger values overflow the operating system's limit.
MAX_MEMORY_MB = 1 << 40


@dataclass(frozen=True, slots=True)
class Budget:
    """Resource limits for one planner call.

    ``time_s`` is wall-clock seconds (``None`` or ``inf``: no limit; ``inf`` is stored as
    ``None``); ``memory_mb`` is the address-space limit of the planner process in MiB
    (``None``: no limit). In-process planners cannot enforce a memory limit and ignore it.
    Limits that no clock or operating system can represent (over ``MAX_TIME_S`` or
    ``MAX_MEMORY_MB``) are a ``ConfigError``, never an ``OverflowError`` later on.
    """

    time_s: float | None = 60.0
    memory_mb: int | None = None

    def __post_init__(self) -> None:
        if self.time_s is not None and math.isinf(self.time_s) and self.time_s > 0:
            object.__setattr__(self, "time_s", None)
        if self.time_s is not None:
            if not self.time_s > 0:
                raise ConfigError(f"time limit must be positive, got {self.time_s!r} s")
            if self.time_s > MAX_TIME_S:
                raise ConfigError(
                    f"time limit {self.time_s:g} s is too large (at most {MAX_TIME_S:g} s); "
                    "use inf for no limit"
                )
        if self.memory_mb is not None:
            if not self.memory_mb > 0:
                raise ConfigError(f"memory limit must be positive, got {self.memory_mb!r} MB")
            if self.memory_mb > MAX_MEMORY_MB:
                raise ConfigError(
                    f"memory limit {self.memory_mb} MB is too large (at most {MAX_MEMORY_MB} MB)"
                )


@dataclass(frozen=True, slots=True)
class PlanResult:
    """The outcome of one planner call.

    ``wall_time_s`` is measured by nsplan around the whole call; ``planner_time_s`` is the time
    the planner itself reports (Fast Downward's driver reports CPU seconds), so the difference
    is nsplan's own overhead. ``stats`` holds what the planner reports, under common keys
    where they exist (``expanded``, ``generated``, ``evaluated``, ``search_time_s``); it is
    read-only. ``message`` explains a non-solved status in one line; ``stderr_tail`` keeps
    the end of an external planner's error output when it failed. ``details`` holds
    planner-specific JSON-able data for traces and records (a pipeline's stage trace, an MCTS
    tree summary, which fallback was used); it is read-only and not part of equality.
    """

    status: Status
    plan: Plan | None = None
    cost: float | None = None
    wall_time_s: float = 0.0
    planner_time_s: float | None = None
    stats: Mapping[str, int | float] = field(default_factory=dict, hash=False)
    planner: str = ""
    config: str = ""
    message: str = ""
    stderr_tail: str = ""
    exit_code: int | None = None
    details: Mapping[str, Any] = field(default_factory=dict, hash=False, compare=False)
    #: True when every action of ``plan`` came from a language model (MCTS on the sampled
    #: tree, the CoT planner), not from a symbolic planner: the paper's "pure" success.
    by_model: bool = field(default=False, compare=False)

    def __post_init__(self) -> None:
        if self.status.solved and self.plan is None:
            raise ValueError(f"a {self.status.value} result needs a plan")
        if not self.status.solved and self.plan is not None:
            raise ValueError(f"a {self.status.value} result cannot carry a plan")
        if self.by_model and self.plan is None:
            raise ValueError("a result without a plan cannot be by the model")
        object.__setattr__(self, "stats", MappingProxyType(dict(self.stats)))
        object.__setattr__(self, "details", MappingProxyType(dict(self.details)))

    @property
    def solved(self) -> bool:
        """Tell whether a plan was found."""
        return self.status.solved

    def to_record(self) -> dict[str, object]:
        """Return a JSON-serialisable record of this result (the plan as step strings)."""
        return {
            "status": self.status.value,
            "planner": self.planner,
            "config": self.config,
            "plan": [str(step) for step in self.plan] if self.plan is not None else None,
            "length": len(self.plan) if self.plan is not None else None,
            "cost": self.cost,
            "wall_time_s": self.wall_time_s,
            "planner_time_s": self.planner_time_s,
            "stats": dict(self.stats),
            "message": self.message,
            "stderr_tail": self.stderr_tail,
            "exit_code": self.exit_code,
            "details": dict(self.details),
            "by_model": self.by_model,
        }


@runtime_checkable
class Planner(Protocol):
    """Anything that turns a task and a budget into a ``PlanResult``."""

    @property
    def name(self) -> str:
        """Return a short, stable name for records ("fd", "bfs", ...)."""
        ...

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Search for a plan of ``task`` within ``budget``; report failures as a status."""
        ...
