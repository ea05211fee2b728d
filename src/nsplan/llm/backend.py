"""The one interface every language-model backend implements, and the cache wraps."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from nsplan.llm.types import Completion, LLMRequest, ModelIdentity, ModelInfo

__all__ = ["LanguageModel"]


@runtime_checkable
class LanguageModel(Protocol):
    """A model that answers requests with samples.

    Backends load lazily: constructing one and reading ``identity`` must not load weights or
    contact a server, so that a cache hit never pays for either.
    """

    @property
    def identity(self) -> ModelIdentity:
        """Return what identifies this model for the cache (cheap, no loading)."""
        ...

    def complete(self, request: LLMRequest) -> Completion:
        """Return ``request.n`` samples, indexed from ``request.first_sample``."""
        ...

    def info(self) -> ModelInfo:
        """Describe the model: context size and whether log-probabilities and n > 1 work."""
        ...

    def close(self) -> None:
        """Release the model or connection; later calls may reload it."""
        ...
