"""What names a model: its identity (for the cache, without loading it) and its info."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["ModelIdentity", "ModelInfo"]


@dataclass(frozen=True, slots=True)
class ModelIdentity:
    """What makes two models the same for the cache, computed without loading the model.

    ``fingerprint`` holds whatever pins the weights down (file size and a hash of its ends,
    a server URL): a different model must not answer from another model's cache entries.
    """

    backend: str
    model: str
    fingerprint: tuple[tuple[str, str], ...] = ()
    #: The plan prompt the model wants (a tuned policy's, from its adapter's manifest), or
    #: None: any prompt, with in-context examples. It says how to ask the model, not which
    #: weights answer, so it is left out of equality and ``to_record`` (cache keys).
    plan_prompt: str | None = field(default=None, compare=False)

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (the cache's part: ``plan_prompt`` is left out)."""
        return {"backend": self.backend, "model": self.model, "fingerprint": dict(self.fingerprint)}


@dataclass(frozen=True, slots=True)
class ModelInfo:
    """What ``nsplan llm info`` reports; None means the backend cannot tell."""

    backend: str
    model: str
    context_size: int | None
    supports_logprobs: bool | None
    supports_n: bool | None
    multimodal: bool | None = False
    details: tuple[tuple[str, str], ...] = ()

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "backend": self.backend,
            "model": self.model,
            "context_size": self.context_size,
            "supports_logprobs": self.supports_logprobs,
            "supports_n": self.supports_n,
            "multimodal": self.multimodal,
            "details": dict(self.details),
        }
