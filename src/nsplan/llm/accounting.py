"""Per-stage accounting of model use: calls, samples, tokens and wall time.

A ledger is a plain object that the pipeline creates per run and passes down; wrapping the
model with ``ledger.meter(model, stage)`` books every call to that stage, so that results can
report, say, how many tokens goal decomposition cost against plan sampling.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from nsplan.errors import ConfigError, LLMError
from nsplan.llm.backend import LanguageModel, ModelWrapper
from nsplan.llm.types import Completion, LLMRequest

__all__ = ["MeteredModel", "ModelError", "StageUsage", "UsageLedger"]

#: Failed calls a ledger keeps in full (the latest ones; a dead server fails every call alike).
_MAX_ERRORS = 20


@dataclass(frozen=True, slots=True)
class ModelError:
    """One model call that failed: the stage, the error's type and its message.

    Kept so that a run whose plan came from a symbolic fallback can say that the model was
    never reached, rather than reporting a plan as if the model had taken part.
    """

    stage: str
    kind: str
    message: str

    def to_record(self) -> dict[str, str]:
        """Return a JSON-able form."""
        return {"stage": self.stage, "kind": self.kind, "message": self.message}


@dataclass(frozen=True, slots=True)
class StageUsage:
    """What one pipeline stage consumed.

    Tokens and wall time count what was spent now: samples answered by the cache count in
    ``cached_samples`` and cost no tokens.
    """

    calls: int = 0
    samples: int = 0
    cached_samples: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    wall_time_s: float = 0.0
    fallback_calls: int = 0
    fallbacks: tuple[str, ...] = field(default=())

    def add(self, completion: Completion) -> StageUsage:
        """Return this usage with one more call booked."""
        names = set(self.fallbacks) | {f.value for f in completion.fallbacks}
        return StageUsage(
            calls=self.calls + 1,
            samples=self.samples + len(completion.samples),
            cached_samples=self.cached_samples + completion.cached_samples,
            prompt_tokens=self.prompt_tokens + completion.usage.prompt_tokens,
            completion_tokens=self.completion_tokens + completion.usage.completion_tokens,
            wall_time_s=self.wall_time_s + completion.usage.wall_time_s,
            fallback_calls=self.fallback_calls + (1 if completion.fallbacks else 0),
            fallbacks=tuple(sorted(names)),
        )

    def __add__(self, other: StageUsage) -> StageUsage:
        return StageUsage(
            self.calls + other.calls,
            self.samples + other.samples,
            self.cached_samples + other.cached_samples,
            self.prompt_tokens + other.prompt_tokens,
            self.completion_tokens + other.completion_tokens,
            self.wall_time_s + other.wall_time_s,
            self.fallback_calls + other.fallback_calls,
            tuple(sorted(set(self.fallbacks) | set(other.fallbacks))),
        )

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form, for result records."""
        return {
            "calls": self.calls,
            "samples": self.samples,
            "cached_samples": self.cached_samples,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "wall_time_s": self.wall_time_s,
            "fallback_calls": self.fallback_calls,
            "fallbacks": list(self.fallbacks),
        }


class UsageLedger:
    """Books completions by stage name; safe to share between threads."""

    def __init__(self) -> None:
        self._stages: dict[str, StageUsage] = {}
        self._errors: deque[ModelError] = deque(maxlen=_MAX_ERRORS)
        self._error_count = 0
        self._lock = threading.Lock()

    def record(self, stage: str, completion: Completion) -> None:
        """Book one completed call to ``stage``."""
        if not stage:
            raise ConfigError("a usage stage needs a name")
        with self._lock:
            self._stages[stage] = self._stages.get(stage, StageUsage()).add(completion)

    def record_error(self, stage: str, error: LLMError) -> None:
        """Book one failed call to ``stage`` (only the latest few are kept in full)."""
        with self._lock:
            self._error_count += 1
            self._errors.append(ModelError(stage, type(error).__name__, str(error)))

    def errors(self) -> tuple[ModelError, ...]:
        """Return the failed calls kept (the latest ``_MAX_ERRORS``), oldest first."""
        with self._lock:
            return tuple(self._errors)

    @property
    def error_count(self) -> int:
        """Return how many calls failed (kept or not)."""
        with self._lock:
            return self._error_count

    def stage(self, stage: str) -> StageUsage:
        """Return what ``stage`` consumed so far (zeros if nothing)."""
        with self._lock:
            return self._stages.get(stage, StageUsage())

    def stages(self) -> Mapping[str, StageUsage]:
        """Return a snapshot of every stage, in the order stages first appeared."""
        with self._lock:
            return dict(self._stages)

    def total(self) -> StageUsage:
        """Return the sum over all stages."""
        total = StageUsage()
        for usage in self.stages().values():
            total = total + usage
        return total

    def to_record(self) -> dict[str, Any]:
        """Return ``{"stages": {...}, "total": {...}}`` for a result record.

        ``errors`` (the failed calls) is added only when a call failed, so records of runs
        without failures keep their shape.
        """
        record: dict[str, Any] = {
            "stages": {name: u.to_record() for name, u in self.stages().items()},
            "total": self.total().to_record(),
        }
        errors = self.errors()
        if errors:
            record["errors"] = [e.to_record() for e in errors]
            record["error_count"] = self.error_count
        return record

    def meter(self, model: LanguageModel, stage: str) -> MeteredModel:
        """Return ``model`` wrapped so that each of its calls is booked to ``stage``."""
        return MeteredModel(model, self, stage)


class MeteredModel(ModelWrapper):
    """A LanguageModel that books every call it forwards to a ledger stage."""

    def __init__(self, model: LanguageModel, ledger: UsageLedger, stage: str) -> None:
        super().__init__(model)
        self._ledger = ledger
        self._stage = stage

    @property
    def stage(self) -> str:
        """Return the stage this wrapper books to."""
        return self._stage

    def complete(self, request: LLMRequest) -> Completion:
        """Forward the call, labelled with the stage for progress displays, and book it.

        A failed call books no usage; its error is kept (``UsageLedger.errors``) and raised
        again. A label already on the request (an outer meter) stays.
        """
        if not request.stage:
            request = replace(request, stage=self._stage)
        try:
            completion = self._model.complete(request)
        except LLMError as exc:
            self._ledger.record_error(self._stage, exc)
            raise
        self._ledger.record(self._stage, completion)
        return completion
