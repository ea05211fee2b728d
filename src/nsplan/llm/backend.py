"""The one interface every language-model backend implements, and the cache wraps."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from nsplan.llm.types import Completion, LLMRequest, ModelIdentity, ModelInfo

__all__ = ["LanguageModel", "ModelWrapper"]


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


class ModelWrapper:
    """The base of the wrappers around a model (cache, meter, deadline): everything but
    ``complete`` goes to the wrapped model, so each wrapper says only what it adds."""

    def __init__(self, model: LanguageModel) -> None:
        self._model = model

    @property
    def identity(self) -> ModelIdentity:
        """Return the wrapped model's identity."""
        return self._model.identity

    @property
    def inner(self) -> LanguageModel:
        """Return the wrapped model."""
        return self._model

    def info(self) -> ModelInfo:
        """Describe the wrapped model (this may load it)."""
        return self._model.info()

    def close(self) -> None:
        """Close the wrapped model (shared wrappers may close it more than once)."""
        self._model.close()
