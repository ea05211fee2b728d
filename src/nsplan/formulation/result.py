"""What the formulation stage returns: each model call it made, and the outcome."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from nsplan.model.task import Task

__all__ = ["FormulationAttempt", "FormulationResult"]


@dataclass(frozen=True, slots=True)
class FormulationAttempt:
    """One model call of the stage: what was asked (by cache key), what came back, verdict."""

    round: int
    kind: str  # "scene" (image description) or "problem"
    request_key: str
    answer: str
    finish_reason: str
    grammar: bool
    error: str | None
    prompt_tokens: int = 0
    completion_tokens: int = 0
    wall_time_s: float = 0.0

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "round": self.round,
            "kind": self.kind,
            "request_key": self.request_key,
            "answer": self.answer,
            "finish_reason": self.finish_reason,
            "grammar": self.grammar,
            "error": self.error,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "wall_time_s": self.wall_time_s,
        }


@dataclass(frozen=True, slots=True)
class FormulationResult:
    """The outcome of the stage.

    ``rounds`` counts problem-writing calls (1 = right first time). ``errors`` has one entry
    per failed round, in order. ``problem_pddl`` is the last answer's problem text (the
    checked problem when ``ok``; empty when no answer held one). ``grammar_used`` is True when
    every problem call was sent with a grammar that the backend applied.
    ``time_limit_reached`` is True when the deadline ended the stage (the last error says so).
    """

    ok: bool
    task: Task | None
    problem_pddl: str
    rounds: int
    errors: tuple[str, ...]
    attempts: tuple[FormulationAttempt, ...]
    grammar_used: bool
    scene: str
    example_source: str
    prompt_version: str
    wall_time_s: float = 0.0
    notes: tuple[str, ...] = field(default=())
    time_limit_reached: bool = False

    @property
    def completion_tokens(self) -> int:
        """Return the tokens the model generated in this stage (all calls)."""
        return sum(a.completion_tokens for a in self.attempts)

    @property
    def failure_reason(self) -> str | None:
        """Return the last error when the stage failed, else None."""
        return None if self.ok else (self.errors[-1] if self.errors else "no answer")

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form for traces."""
        return {
            "ok": self.ok,
            "problem_pddl": self.problem_pddl,
            "rounds": self.rounds,
            "errors": list(self.errors),
            "failure_reason": self.failure_reason,
            "attempts": [a.to_record() for a in self.attempts],
            "grammar_used": self.grammar_used,
            "scene": self.scene,
            "example_source": self.example_source,
            "prompt_version": self.prompt_version,
            "wall_time_s": self.wall_time_s,
            "notes": list(self.notes),
            "time_limit_reached": self.time_limit_reached,
        }
