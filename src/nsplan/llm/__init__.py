"""The language-model layer: one interface, several backends, a persistent cache.

::

    from nsplan.llm import ChatMessage, LLMRequest, make_model, line_logprobs

    model = make_model("embedded")          # or "gguf:PATH", "openai:MODEL", "hf:DIR"
    done = model.complete(LLMRequest(messages=(ChatMessage("user", "Plan: ..."),), n=5))
    for sample in done.samples:
        for line in line_logprobs(sample):  # an action's weight is its line's log-probability
            ...

Wrap the model with ``CachedModel(model, LLMCache(path))`` to record and replay calls, and
with ``UsageLedger().meter(model, "stage")`` to account for them per pipeline stage. A
request's ``deadline`` (``Deadline.after(30)``) stops generation when it passes (the sample
ends with ``FinishReason.TIME`` and is never cached); ``WatchedModel`` puts one deadline and
one progress callback on every call of a run.
Backends load lazily: nothing is loaded or contacted until the first ``complete``.
"""

from nsplan.llm.accounting import MeteredModel, StageUsage, UsageLedger
from nsplan.llm.adapter import SHIPPED_ADAPTER, AdapterInfo, load_adapter, shipped_adapter_dir
from nsplan.llm.backend import LanguageModel
from nsplan.llm.cache import CachedModel, CacheMode
from nsplan.llm.cache_keys import request_key, sample_key
from nsplan.llm.cache_store import CacheStats, LLMCache
from nsplan.llm.logprobs import (
    LineLogprob,
    frequency_logweights,
    line_logprobs,
    span_logprob,
    span_tokens,
)
from nsplan.llm.spec import (
    BACKENDS,
    DEFAULT_SPEC,
    ENV_LLM,
    LLMSpec,
    default_spec,
    make_model,
    parse_spec,
)
from nsplan.llm.types import (
    ChatMessage,
    Completion,
    Deadline,
    Fallback,
    FinishReason,
    Image,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    Progress,
    ProgressCallback,
    Sample,
    Token,
    Usage,
    sample_seed,
)
from nsplan.llm.watch import WatchedModel

__all__ = [
    "BACKENDS",
    "DEFAULT_SPEC",
    "ENV_LLM",
    "SHIPPED_ADAPTER",
    "AdapterInfo",
    "CacheMode",
    "CacheStats",
    "CachedModel",
    "ChatMessage",
    "Completion",
    "Deadline",
    "Fallback",
    "FinishReason",
    "Image",
    "LLMCache",
    "LLMRequest",
    "LLMSpec",
    "LanguageModel",
    "LineLogprob",
    "MeteredModel",
    "ModelIdentity",
    "ModelInfo",
    "Progress",
    "ProgressCallback",
    "Sample",
    "StageUsage",
    "Token",
    "Usage",
    "UsageLedger",
    "WatchedModel",
    "default_spec",
    "frequency_logweights",
    "line_logprobs",
    "load_adapter",
    "make_model",
    "parse_spec",
    "request_key",
    "sample_key",
    "sample_seed",
    "shipped_adapter_dir",
    "span_logprob",
    "span_tokens",
]
