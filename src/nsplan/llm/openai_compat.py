"""Any OpenAI-compatible HTTP server through the official ``openai`` SDK.

OpenAI itself, vLLM, SGLang, llama.cpp's server, Ollama and LiteLLM all speak this protocol,
but not all of it: some refuse or ignore ``n > 1``, some never return log-probabilities. The
backend detects both (from the server's error or from what the reply lacks), falls back to one
request per sample and to samples without tokens, remembers that for later calls, and records
it in ``Completion.fallbacks`` so that results say how their weights were obtained.
Retries and the mapping of HTTP errors live in ``openai_errors``, the configuration in
``openai_config`` (``OpenAIConfig`` is importable from here too).
"""

from __future__ import annotations

import json
import random
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any, TypeVar

from nsplan.errors import (
    LLMConfigError,
    LLMConnectionError,
    LLMResponseError,
)
from nsplan.llm._reply import build_sample, reply_choices, reply_usage
from nsplan.llm.openai_config import GRAMMAR_FIELDS, OpenAIConfig
from nsplan.llm.openai_errors import Refused, RetryPolicy, with_retries
from nsplan.llm.types import (
    ChatMessage,
    Completion,
    Fallback,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    Sample,
    Usage,
    merge_fallbacks,
    sample_seed,
)

__all__ = ["OpenAICompatModel", "OpenAIConfig"]

_CONTEXT_KEYS = ("max_model_len", "context_length", "context_window", "max_context_length")

T = TypeVar("T")


class OpenAICompatModel:
    """A model behind an OpenAI-compatible endpoint; no connection is made until first use."""

    def __init__(
        self,
        config: OpenAIConfig,
        *,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.perf_counter,
        rng: random.Random | None = None,
    ) -> None:
        self._config = config
        self._sleep = sleep
        self._clock = clock
        self._rng = rng if rng is not None else random.Random(0)
        self._client: Any = None
        self._lock = threading.Lock()
        # What the server turned out to support: None until a reply or an error tells.
        self._native_n: bool | None = None
        self._logprobs: bool | None = None
        fingerprint: tuple[tuple[str, str], ...] = (("base_url", config.url),)
        if config.grammar != "none":
            # Constrained and dropped-grammar samples must not answer for each other.
            fingerprint += (("grammar", config.grammar),)
        self._identity = ModelIdentity("openai", config.model, fingerprint)

    @property
    def identity(self) -> ModelIdentity:
        """Return the model name and the server URL."""
        return self._identity

    @property
    def config(self) -> OpenAIConfig:
        """Return the connection settings."""
        return self._config

    def _get_client(self) -> Any:
        with self._lock:
            if self._client is None:
                import openai

                key = self._config.api_key
                if not key:
                    if self._config.base_url is None:
                        raise LLMConfigError(
                            "no API key for OpenAI: set OPENAI_API_KEY, or point --llm-base-url "
                            "(or OPENAI_BASE_URL) at a local OpenAI-compatible server"
                        )
                    key = "not-needed"  # local servers ignore it; the SDK wants one
                self._client = openai.OpenAI(
                    api_key=key,
                    base_url=self._config.url,
                    timeout=self._timeout(self._config.timeout_s),
                    max_retries=0,
                )
            return self._client

    def close(self) -> None:
        """Close the HTTP connection pool."""
        with self._lock:
            if self._client is not None:
                self._client.close()
                self._client = None

    # -- requests -------------------------------------------------------------------------

    def complete(self, request: LLMRequest) -> Completion:
        """Return ``request.n`` samples, falling back where the server falls short."""
        start = self._clock()
        pending = list(request.sample_indices)
        samples: list[Sample] = []
        prompt_tokens = completion_tokens = 0
        want_logprobs = self._logprobs is not False
        while pending:
            if request.deadline is not None and request.deadline.passed():
                # No time for the rest: empty TIME samples, which no cache stores.
                samples.extend(Sample.not_started(i) for i in pending)
                break
            batch = len(pending) if self._native_n is not False else 1
            try:
                reply, elapsed = self._generate(request, batch, pending[0], want_logprobs)
            except LLMConnectionError as exc:
                if _waited_out(exc) and request.deadline is not None:
                    if request.deadline.passed():
                        continue  # the wait was cut by the deadline: the loop ends above
                raise
            except Refused as refused:
                if refused.param == "n" and batch > 1:
                    self._native_n = False
                    continue
                if refused.param == "logprobs" and want_logprobs:
                    self._logprobs = want_logprobs = False
                    continue
                raise refused.error from refused.error.__cause__
            choices = reply_choices(reply, chat=request.is_chat, source=self._config.url)
            if batch > 1:
                self._native_n = len(choices) >= batch
            choices = choices[:batch]
            if want_logprobs and any(c.tokens for c in choices):
                self._logprobs = True
            p_tok, c_tok = reply_usage(reply)
            prompt_tokens += p_tok or 0
            completion_tokens += c_tok or 0
            for choice, index in zip(choices, pending, strict=False):
                n_out = len(choice.tokens) if choice.tokens else (c_tok or 0) // len(choices)
                usage = Usage(p_tok or 0, n_out, elapsed / len(choices))
                samples.append(build_sample(choice, index, usage))
            pending = pending[len(choices) :]
        if request.n > 1 and self._native_n is False:
            # Marked on every sample, so a completion rebuilt from the cache says so too.
            samples = [_with_fallback(s, Fallback.N_SEPARATE_REQUESTS) for s in samples]
        if request.grammar is not None and GRAMMAR_FIELDS[self._config.grammar] is None:
            samples = [_with_fallback(s, Fallback.NO_GRAMMAR) for s in samples]
        frozen = tuple(samples)
        usage = Usage(prompt_tokens, completion_tokens, self._clock() - start)
        return Completion(frozen, usage, self._config.model, merge_fallbacks(frozen))

    def _generate(
        self, request: LLMRequest, n: int, first_index: int, logprobs: bool
    ) -> tuple[dict[str, Any], float]:
        """Send one generation request; return the parsed JSON reply and its wall time."""
        client = self._get_client()
        kwargs: dict[str, Any] = {
            "model": self._config.model,
            "temperature": request.temperature,
            "top_p": request.top_p,
            "max_tokens": request.max_tokens,
        }
        if n > 1:
            kwargs["n"] = n
        seed = sample_seed(request.seed, first_index)
        if seed is not None:
            kwargs["seed"] = seed
        if request.stop:
            kwargs["stop"] = list(request.stop)
        field = GRAMMAR_FIELDS[self._config.grammar]
        if request.grammar is not None and field is not None:
            kwargs["extra_body"] = {field: request.grammar}  # not an OpenAI parameter
        if request.is_chat:
            kwargs["messages"] = [m.to_openai() for m in request.messages]
            if logprobs:
                kwargs["logprobs"] = True
                kwargs["top_logprobs"] = 1
            create = client.chat.completions.with_raw_response.create
        else:
            kwargs["prompt"] = request.prompt
            if logprobs:
                kwargs["logprobs"] = 1
            create = client.completions.with_raw_response.create
        start = self._clock()
        limit = None if request.deadline is None else request.deadline.remaining()
        raw = self._with_retries(
            lambda timeout: create(**kwargs, timeout=timeout), refusable=True, limit_s=limit
        )
        elapsed = self._clock() - start
        return self._json(raw), elapsed

    def _json(self, raw: Any) -> dict[str, Any]:
        text = raw.text
        try:
            data = json.loads(text)
        except ValueError:
            preview = text[:200] + ("..." if len(text) > 200 else "")
            raise LLMResponseError(
                f"the server at {self._config.url} sent a reply that is not JSON: {preview!r}"
            ) from None
        if not isinstance(data, dict):
            raise LLMResponseError(
                f"the server at {self._config.url} sent JSON that is not an object"
            )
        return data

    def _policy(self) -> RetryPolicy:
        cfg = self._config
        return RetryPolicy(
            url=cfg.url,
            model=cfg.model,
            attempts=cfg.max_retries + 1,
            backoff_s=cfg.backoff_s,
            max_backoff_s=cfg.max_backoff_s,
            timeout_s=cfg.timeout_s,
            total_timeout_s=cfg.total_timeout_s,
        )

    def _timeout(self, read_s: float) -> Any:
        import openai

        connect = min(self._config.connect_timeout_s, read_s)
        return openai.Timeout(read_s, connect=connect)

    def _with_retries(
        self, call: Callable[[Any], T], *, refusable: bool = False, limit_s: float | None = None
    ) -> T:
        """Run ``call(timeout)`` with retries, all within ``total_timeout_s`` (and ``limit_s``).

        Each attempt gets the read timeout or what is left of the total, whichever is less;
        no attempt starts with less than a tenth of a second left. ``limit_s`` is what is left
        of the request's deadline: a server cannot be told to stop, so the wait is cut instead.
        """
        total = self._config.total_timeout_s
        if limit_s is not None:
            total = max(min(total, limit_s), 0.1)
        deadline = self._clock() + total

        def left() -> float:
            return deadline - self._clock()

        def attempt() -> T:
            return call(self._timeout(max(min(self._config.timeout_s, left()), 0.1)))

        return with_retries(
            attempt,
            self._policy(),
            sleep=lambda s: self._sleep(max(min(s, left() - 0.1), 0.0)),
            rng=self._rng,
            refusable=refusable,
            keep_going=lambda: left() > 0.1,
        )

    # -- description ----------------------------------------------------------------------

    def info(self) -> ModelInfo:
        """Describe the model from the server's /models listing.

        Whether the server does n > 1 and log-probabilities is known only from a generation:
        from earlier calls of this object, or, with the ``probe`` option, from a one-token
        two-sample request sent now. Without either it is reported as unknown (None), never
        guessed, and nothing billable is sent.
        """
        client = self._get_client()
        details: list[tuple[str, str]] = [("base_url", self._config.url)]
        context = self._config.context_size
        entry = self._model_entry(client)
        if entry is None:
            details.append(("listed_by_server", "unknown (no /models endpoint)"))
        elif not entry:
            details.append(("listed_by_server", "no"))
        else:
            details.append(("listed_by_server", "yes"))
            if context is None:
                context = _context_from_entry(entry)
        if self._config.probe:
            probe = LLMRequest(
                messages=(ChatMessage("user", "Say OK."),), n=2, max_tokens=1, temperature=1.0
            )
            self.complete(probe)
            if self._logprobs is None:  # asked for, and the reply came without them
                self._logprobs = False
            details.append(("probe", "sent (one request, n=2, max_tokens=1)"))
        else:
            details.append(
                ("probe", "not sent: add ?probe=1 to test n and logprobs (a billable request)")
            )
        if self._native_n is not None:
            strategy = "native n" if self._native_n else "one request per sample"
            details.append(("n_strategy", strategy))
        return ModelInfo(
            backend="openai",
            model=self._config.model,
            context_size=context,
            supports_logprobs=self._logprobs,
            supports_n=self._native_n,
            multimodal=None,
            details=tuple(details),
        )

    def _model_entry(self, client: Any) -> dict[str, Any] | None:
        """Return this model's /models entry, {} if it is not listed, None if no listing."""
        import openai

        try:
            raw = self._with_retries(
                lambda timeout: client.models.with_raw_response.list(timeout=timeout)
            )
        except LLMConfigError as exc:
            if isinstance(exc.__cause__, openai.NotFoundError):
                return None
            raise
        except LLMResponseError:
            return None
        try:
            data = json.loads(raw.text)
        except ValueError:
            return None
        entries = data.get("data") if isinstance(data, Mapping) else None
        if not isinstance(entries, list):
            return None
        for item in entries:
            if isinstance(item, dict) and item.get("id") == self._config.model:
                return item
        return {}


def _waited_out(exc: LLMConnectionError) -> bool:
    """Return True for an error that was a timeout (not a refused connection or HTTP 5xx)."""
    import openai

    return isinstance(exc.__cause__, openai.APITimeoutError)


def _with_fallback(sample: Sample, fallback: Fallback) -> Sample:
    found = set(sample.fallbacks) | {fallback}
    return replace(sample, fallbacks=tuple(f for f in Fallback if f in found))


def _context_from_entry(entry: Mapping[str, Any]) -> int | None:
    for key in _CONTEXT_KEYS:
        value = entry.get(key)
        if isinstance(value, int) and value > 0:
            return value
    meta = entry.get("meta")
    if isinstance(meta, Mapping) and isinstance(meta.get("n_ctx"), int):
        return int(meta["n_ctx"])
    return None
