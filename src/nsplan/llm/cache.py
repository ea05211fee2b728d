"""The caching wrapper: a LanguageModel that answers from an LLMCache and records misses.

Every sample is stored under a hash of the model's identity, the request (everything that
shapes the sample's distribution) and the sample's index (see ``cache_keys``). Sample ``i``
does not depend on how many samples were asked for, so a later request for more samples pays
only for the new ones.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from enum import StrEnum

from nsplan.errors import CacheMissError, ConfigError, LLMResponseError
from nsplan.llm.backend import LanguageModel, ModelWrapper
from nsplan.llm.cache_keys import request_key, sample_key
from nsplan.llm.cache_store import LLMCache
from nsplan.llm.types import (
    Completion,
    LLMRequest,
    Usage,
    merge_fallbacks,
)

__all__ = ["CacheMode", "CachedModel"]


class CacheMode(StrEnum):
    """How a CachedModel uses its cache."""

    READ_WRITE = "rw"  # answer hits from the cache, call the model for misses and store them
    REPLAY = "replay"  # answer only from the cache; a miss is a CacheMissError
    OFF = "off"  # always call the model, store nothing

    @classmethod
    def parse(cls, value: str) -> CacheMode:
        """Read a --cache-mode value."""
        try:
            return cls(value)
        except ValueError:
            names = ", ".join(m.value for m in cls)
            raise ConfigError(f"cache mode must be one of {names}, not {value!r}") from None


class CachedModel(ModelWrapper):
    """A LanguageModel that answers from an LLMCache and calls the wrapped model for misses.

    The wrapped model is only touched on a miss (or by ``info``), so a fully cached run never
    loads weights or contacts a server. Nothing is stored from a call that raised, nor any
    sample that the request's deadline cut short (``FinishReason.TIME``).
    """

    def __init__(
        self,
        model: LanguageModel,
        cache: LLMCache | None,
        mode: CacheMode = CacheMode.READ_WRITE,
        *,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if cache is None and mode is not CacheMode.OFF:
            raise ConfigError(f"cache mode {mode.value!r} needs a cache file")
        if cache is not None and cache.readonly and mode is CacheMode.READ_WRITE:
            # Found now, not after the model has spent a call whose answer could not be kept.
            raise ConfigError(
                f"cache mode rw needs a writable cache, but {cache.path} was opened read-only: "
                "use --cache-mode replay, or pass a writable --cache path"
            )
        super().__init__(model)
        self._cache = cache
        self._mode = mode
        self._clock = clock

    @property
    def mode(self) -> CacheMode:
        """Return how the cache is used."""
        return self._mode

    @property
    def cache(self) -> LLMCache | None:
        """Return the cache (None when the mode is off)."""
        return self._cache

    def close(self) -> None:
        """Close the wrapped model and the cache."""
        self._model.close()
        if self._cache is not None:
            self._cache.close()

    def complete(self, request: LLMRequest) -> Completion:
        """Answer from the cache where possible; see the class docstring."""
        if self._mode is CacheMode.OFF or self._cache is None:
            return self._model.complete(request)
        start = self._clock()
        identity = self._model.identity
        rkey = request_key(identity, request)
        indices = list(request.sample_indices)
        keys = {i: sample_key(rkey, i) for i in indices}
        hits = self._cache.get_many(keys.values())
        missing = [i for i in indices if keys[i] not in hits]
        if not missing:
            samples = tuple(hits[keys[i]] for i in indices)
            usage = Usage(0, 0, self._clock() - start)
            return Completion(
                samples, usage, identity.model, merge_fallbacks(samples), len(indices)
            )
        if self._mode is CacheMode.REPLAY:
            raise CacheMissError(
                f"replay-only cache {self._cache.path} has no sample {missing[0]} of this "
                f"request to {identity.model} ({len(missing)} of {len(indices)} samples missing, "
                f"request key {rkey[:16]}...): record it first with --cache-mode rw"
            )
        first = missing[0]
        fresh = self._model.complete(request.with_samples(first, indices[-1] - first + 1))
        by_index = {s.index: s for s in fresh.samples}
        if sorted(by_index) != list(range(first, indices[-1] + 1)):
            raise LLMResponseError(
                f"{identity.model} returned samples {sorted(by_index)}, expected "
                f"{first}..{indices[-1]}"
            )
        # A sample the deadline cut is not what the request asked for: a later call with more
        # time must generate it again, not replay the stub.
        complete = (by_index[i] for i in missing if not by_index[i].timed_out)
        self._cache.put(rkey, identity, request, complete)
        samples = tuple(by_index[i] if i in missing else hits[keys[i]] for i in indices)
        cached = len(indices) - len(missing)
        fallbacks = merge_fallbacks(samples, *fresh.fallbacks)
        return Completion(samples, fresh.usage, fresh.model, fallbacks, cached)
