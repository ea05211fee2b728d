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
from dataclasses import dataclass, field, replace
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


class _StageCounts(Protocol):
    """What a usage ledger says one stage consumed (``nsplan.llm.StageUsage`` fits)."""

    @property
    def calls(self) -> int: ...
    @property
    def samples(self) -> int: ...
    @property
    def cached_samples(self) -> int: ...
    @property
    def prompt_tokens(self) -> int: ...
    @property
    def completion_tokens(self) -> int: ...
    @property
    def wall_time_s(self) -> float: ...


class UsageSource(Protocol):
    """A usage ledger as a planner reads it (``nsplan.llm.UsageLedger`` fits).

    A protocol, not the ledger's class: this layer does not import the model layer.
    """

    def stages(self) -> Mapping[str, _StageCounts]:
        """Return a snapshot of every stage's usage."""
        ...

    @property
    def error_count(self) -> int:
        """Return how many calls failed so far."""
        ...


@dataclass(frozen=True, slots=True)
class ModelUsage:
    """What one ``solve`` spent on language-model calls, read from the usage ledger.

    The difference between two readings of the one ledger (``UsageMark``), never a count
    kept beside it, so every planner of a method reports the same numbers the ledger holds.
    ``stages`` holds the same counts per ledger stage that took calls, in the ledger's order;
    ``errors`` counts failed calls (booked by the ledger, not in ``calls``).
    """

    calls: int = 0
    samples: int = 0
    cached_samples: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    wall_time_s: float = 0.0
    errors: int = 0
    stages: tuple[tuple[str, ModelUsage], ...] = ()

    def to_record(self) -> dict[str, object]:
        """Return a JSON-able form (``stages`` as a mapping from stage name)."""
        return {
            "calls": self.calls,
            "samples": self.samples,
            "cached_samples": self.cached_samples,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "wall_time_s": self.wall_time_s,
            "errors": self.errors,
            "stages": {name: usage.to_record() for name, usage in self.stages},
        }


@dataclass(frozen=True, slots=True)
class UsageMark:
    """A reading of a usage ledger at the start of a ``solve``, to take the difference of.

    A ledger may be shared by every stage of a method and by the runs of a sweep, so a
    result reports only what was booked between its mark and its end.
    """

    stages: tuple[tuple[str, ModelUsage], ...]
    error_count: int

    @classmethod
    def of(cls, source: UsageSource) -> UsageMark:
        """Read ``source`` now."""
        return cls(
            tuple((name, _read(usage)) for name, usage in source.stages().items()),
            source.error_count,
        )

    def usage(self, source: UsageSource) -> ModelUsage:
        """Return what ``source`` booked since this mark (stages without new calls left out)."""
        before = dict(self.stages)
        stages: list[tuple[str, ModelUsage]] = []
        for name, counts in source.stages().items():
            now, was = _read(counts), before.get(name, ModelUsage())
            if now.calls == was.calls:
                continue
            stages.append((name, _minus(now, was)))
        total = ModelUsage()
        for _, usage in stages:
            total = _plus(total, usage)
        errors = source.error_count - self.error_count
        return replace(total, errors=errors, stages=tuple(stages))


#: The counts a ledger stage and a ``ModelUsage`` share.
_COUNTS = (
    "calls",
    "samples",
    "cached_samples",
    "prompt_tokens",
    "completion_tokens",
    "wall_time_s",
)


def _read(usage: _StageCounts) -> ModelUsage:
    counts: dict[str, Any] = {name: getattr(usage, name) for name in _COUNTS}
    return ModelUsage(**counts)


def _minus(a: ModelUsage, b: ModelUsage) -> ModelUsage:
    counts: dict[str, Any] = {name: getattr(a, name) - getattr(b, name) for name in _COUNTS}
    return ModelUsage(**counts)


def _plus(a: ModelUsage, b: ModelUsage) -> ModelUsage:
    counts: dict[str, Any] = {name: getattr(a, name) + getattr(b, name) for name in _COUNTS}
    return ModelUsage(**counts)


@dataclass(frozen=True, slots=True)
class SolvedBy:
    """Who made the sub-plans of a decomposing method's plan, counted by sub-problem.

    ``model``: the subgoal planner's model (MCTS on its sampled tree); ``symbolic``: a
    symbolic subgoal planner; ``fallback``: a fallback after the subgoal planner failed;
    ``resplit``: subgoals the subgoal planner could not finish that were decomposed again.
    """

    model: int = 0
    symbolic: int = 0
    fallback: int = 0
    resplit: int = 0

    def to_record(self) -> dict[str, int]:
        """Return a JSON-able form (the keys of the benchmark records' ``solved_by``)."""
        return {
            "model": self.model,
            "symbolic": self.symbolic,
            "fallback": self.fallback,
            "resplit": self.resplit,
        }


#: The stage a result without a plan failed in when its planner names none: a bare planner
#: only plans.
PLANNING_STAGE = "planning"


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
    tree summary); it is read-only and not part of equality.

    What a harness reads is a typed field, not a ``details`` key: ``failure_stage`` and
    ``failure_reason`` (None for a solved result; for one without a plan, where and why it
    failed: a planner that names no stage failed in ``"planning"``, and its reason is its
    message, or its status when it has none), ``fallback`` (which fallback was used, in words;
    None: none), ``by_model`` (pure success), ``solved_by`` (a decomposing method's sub-plans
    by who made them; None for a planner that does not decompose) and ``usage`` (the model
    calls of this solve, from the usage ledger; None for a planner that keeps no ledger).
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
    failure_stage: str | None = field(default=None, compare=False)
    failure_reason: str | None = field(default=None, compare=False)
    fallback: str | None = field(default=None, compare=False)
    solved_by: SolvedBy | None = field(default=None, compare=False)
    usage: ModelUsage | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.status.solved and self.plan is None:
            raise ValueError(f"a {self.status.value} result needs a plan")
        if not self.status.solved and self.plan is not None:
            raise ValueError(f"a {self.status.value} result cannot carry a plan")
        if self.by_model and self.plan is None:
            raise ValueError("a result without a plan cannot be by the model")
        if self.status.solved and (self.failure_stage or self.failure_reason):
            raise ValueError(f"a {self.status.value} result has no failure stage or reason")
        if not self.status.solved:
            if not self.failure_stage:
                object.__setattr__(self, "failure_stage", PLANNING_STAGE)
            if not self.failure_reason:
                object.__setattr__(self, "failure_reason", self.message or self.status.value)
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
            "failure_stage": self.failure_stage,
            "failure_reason": self.failure_reason,
            "fallback": self.fallback,
            "solved_by": self.solved_by.to_record() if self.solved_by is not None else None,
            "usage": self.usage.to_record() if self.usage is not None else None,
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
