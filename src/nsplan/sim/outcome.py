"""The result of a simulated run: the physical verdict, the facts read back, what failed where."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nsplan.model import Atom, Literal, atom_str


@dataclass(frozen=True, slots=True)
class SimFailure:
    """An execution failure: the 0-based step (primitive call) and why it failed."""

    index: int
    call: str
    reason: str

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (``step`` is 1-based)."""
        return {
            "index": self.index,
            "step": self.index + 1,
            "call": self.call,
            "reason": self.reason,
        }


@dataclass(frozen=True, slots=True)
class SimOutcome:
    """What happened in the simulator.

    ``goal_holds`` is true only if every primitive executed and the facts read back from the
    physical world satisfy the goal; ``facts`` are those read-back facts (from object poses,
    not from the plan); ``files`` are the written artefacts, relative to the output directory.
    """

    domain: str
    goal_holds: bool
    facts: frozenset[Atom]
    unmet_goals: tuple[Literal, ...]
    failure: SimFailure | None
    steps_executed: int
    steps_total: int
    sim_time_s: float
    wall_time_s: float
    frames: int
    files: tuple[str, ...]
    scene_description: str

    def to_record(self) -> dict[str, Any]:
        """Return the JSON-able record written as ``outcome.json``."""
        return {
            "domain": self.domain,
            "goal_holds": self.goal_holds,
            "facts": sorted(atom_str(a) for a in self.facts),
            "unmet_goals": [str(g) for g in self.unmet_goals],
            "failure": self.failure.to_record() if self.failure is not None else None,
            "steps_executed": self.steps_executed,
            "steps_total": self.steps_total,
            "sim_time_s": round(self.sim_time_s, 4),
            "sim_s_per_primitive": round(self.sim_time_s / max(1, self.steps_executed), 4),
            "wall_time_s": round(self.wall_time_s, 3),
            "frames": self.frames,
            "files": list(self.files),
            "scene_description": self.scene_description,
        }
