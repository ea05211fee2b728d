"""The values that cross the language-model interface: requests, samples, tokens, usage.

Everything here is a frozen dataclass with tuple fields, so a request can be hashed into a
cache key and a completion can be shared between threads without copying. This module holds
the answer side (samples, tokens, usage, finish reasons) and re-exports the request side
(``nsplan.llm.request``) and the model's identity (``nsplan.llm.identity``), so that every
value of the interface is importable from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from nsplan.errors import LLMResponseError
from nsplan.llm.identity import ModelIdentity, ModelInfo
from nsplan.llm.request import (
    ChatMessage,
    Deadline,
    Image,
    LLMRequest,
    Progress,
    ProgressCallback,
    sample_seed,
)

__all__ = [
    "ChatMessage",
    "Completion",
    "Deadline",
    "Fallback",
    "FinishReason",
    "Image",
    "LLMRequest",
    "ModelIdentity",
    "ModelInfo",
    "Progress",
    "ProgressCallback",
    "Sample",
    "Token",
    "Usage",
    "merge_fallbacks",
    "sample_seed",
]


class FinishReason(StrEnum):
    """Why a sample ended: a stop string or end-of-turn, the token limit, or something else.

    ``TIME`` is nsplan's own: the request's deadline passed and the backend stopped generating.
    Such a sample is cut short (possibly empty, if it never started), and no cache stores it,
    because a later call with more time would have gone on.
    """

    STOP = "stop"
    LENGTH = "length"
    CONTENT_FILTER = "content_filter"
    TIME = "time"
    OTHER = "other"

    @classmethod
    def parse(cls, value: object) -> FinishReason:
        """Map a server's finish reason onto ours; unknown reasons become OTHER."""
        if value in ("stop", "eos", "end_turn", "stop_sequence"):
            return cls.STOP
        if value in ("length", "max_tokens"):
            return cls.LENGTH
        if value == "content_filter":
            return cls.CONTENT_FILTER
        return cls.OTHER


class Fallback(StrEnum):
    """A way a backend fell short of the request, recorded so results stay honest."""

    #: The server refused or ignored ``n > 1``: the samples came from separate requests.
    N_SEPARATE_REQUESTS = "n_separate_requests"
    #: The server returned no log-probabilities: weights must come from sample frequencies.
    NO_LOGPROBS = "no_logprobs"
    #: The token texts did not spell the sample text exactly; offsets were aligned by diff.
    APPROXIMATE_OFFSETS = "approximate_offsets"
    #: The backend cannot apply a grammar constraint: the sample was drawn unconstrained.
    NO_GRAMMAR = "no_grammar"


@dataclass(frozen=True, slots=True)
class Token:
    """One generated token: its text, its log-probability, and where it starts in the sample.

    The tokens of a sample tile its text: ``offset`` of each token is the end of the one before,
    and ``sample.text[t.offset : t.end] == t.text``. A token that produced only part of a
    multi-byte character has empty text; its bytes belong to the next token's character.
    """

    text: str
    logprob: float
    offset: int

    @property
    def end(self) -> int:
        """Return the offset just past this token's text."""
        return self.offset + len(self.text)


@dataclass(frozen=True, slots=True)
class Usage:
    """What a call consumed: prompt and completion tokens, and wall time in the model."""

    prompt_tokens: int = 0
    completion_tokens: int = 0
    wall_time_s: float = 0.0

    def __add__(self, other: Usage) -> Usage:
        return Usage(
            self.prompt_tokens + other.prompt_tokens,
            self.completion_tokens + other.completion_tokens,
            self.wall_time_s + other.wall_time_s,
        )

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "wall_time_s": self.wall_time_s,
        }

    @classmethod
    def from_record(cls, data: dict[str, Any]) -> Usage:
        """Rebuild from ``to_record`` output."""
        return cls(
            int(data["prompt_tokens"]), int(data["completion_tokens"]), float(data["wall_time_s"])
        )


@dataclass(frozen=True, slots=True)
class Sample:
    """One sampled continuation.

    ``usage`` is what this sample cost when it was generated (its share of the call's wall
    time); ``cached`` says whether it came from the cache this time. ``tokens`` is empty when
    the backend gave no log-probabilities (see ``fallbacks``).
    """

    index: int
    text: str
    tokens: tuple[Token, ...]
    finish_reason: FinishReason
    usage: Usage = field(default_factory=Usage)
    fallbacks: tuple[Fallback, ...] = ()
    cached: bool = False

    @property
    def timed_out(self) -> bool:
        """Return True when the request's deadline cut this sample short."""
        return self.finish_reason is FinishReason.TIME

    @classmethod
    def not_started(cls, index: int) -> Sample:
        """Return the empty sample of an index the deadline left no time for."""
        return cls(index, "", (), FinishReason.TIME)

    @property
    def has_logprobs(self) -> bool:
        """Return True when token log-probabilities are available for this sample."""
        return Fallback.NO_LOGPROBS not in self.fallbacks and (bool(self.tokens) or not self.text)

    @property
    def logprob(self) -> float:
        """Return the log-probability of the whole sample (the sum over its tokens)."""
        return math.fsum(t.logprob for t in self.tokens)

    def to_record(self) -> dict[str, Any]:
        """Return a compact JSON-able form (tokens as ``[text, logprob, offset]`` triples)."""
        return {
            "index": self.index,
            "text": self.text,
            "tokens": [[t.text, t.logprob, t.offset] for t in self.tokens],
            "finish_reason": self.finish_reason.value,
            "usage": self.usage.to_record(),
            "fallbacks": [f.value for f in self.fallbacks],
        }

    @classmethod
    def from_record(cls, data: dict[str, Any], *, cached: bool = False) -> Sample:
        """Rebuild from ``to_record`` output; raises LLMResponseError if it is not that shape."""
        try:
            tokens = tuple(Token(str(t), float(lp), int(o)) for t, lp, o in data["tokens"])
            return cls(
                index=int(data["index"]),
                text=str(data["text"]),
                tokens=tokens,
                finish_reason=FinishReason(data["finish_reason"]),
                usage=Usage.from_record(data["usage"]),
                fallbacks=tuple(Fallback(f) for f in data["fallbacks"]),
                cached=cached,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise LLMResponseError(f"not a stored sample: {exc}") from exc


@dataclass(frozen=True, slots=True)
class Completion:
    """The answer to one request: its samples, in index order.

    ``usage`` is what this call consumed from the model now: a full cache hit costs no tokens
    and only the lookup time. Each sample keeps the usage it had when it was generated.
    """

    samples: tuple[Sample, ...]
    usage: Usage
    model: str
    fallbacks: tuple[Fallback, ...] = ()
    cached_samples: int = 0

    @property
    def texts(self) -> tuple[str, ...]:
        """Return the sample texts, in order."""
        return tuple(s.text for s in self.samples)

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "model": self.model,
            "usage": self.usage.to_record(),
            "fallbacks": [f.value for f in self.fallbacks],
            "cached_samples": self.cached_samples,
            "samples": [s.to_record() | {"cached": s.cached} for s in self.samples],
        }


def merge_fallbacks(samples: tuple[Sample, ...], *extra: Fallback) -> tuple[Fallback, ...]:
    """Return the union of the samples' fallbacks and ``extra``, in a stable order."""
    seen = {f for s in samples for f in s.fallbacks} | set(extra)
    return tuple(f for f in Fallback if f in seen)
