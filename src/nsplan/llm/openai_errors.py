"""Retries with backoff, and HTTP errors mapped onto nsplan's typed errors, for ``openai:``.

Retries are ours, not the SDK's (its ``max_retries`` is set to 0), so that the clock, the sleep
and the jitter are injected and tests run without waiting. A call is retried on timeouts,
connection errors, 408/409/429 and 5xx; every other HTTP error is mapped at once onto the
error a user can act on (a bad key, an unknown model, a prompt too long for the context), or
onto a refusal of a parameter the backend can do without (``n``, ``logprobs``).
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from nsplan.errors import ContextOverflowError, LLMConfigError, LLMConnectionError, LLMResponseError

__all__ = ["Refused", "RetryPolicy", "server_message", "with_retries"]

T = TypeVar("T")

# Servers word these refusals differently; these patterns cover OpenAI, vLLM, llama.cpp,
# SGLang and LiteLLM messages seen in practice.
_OVERFLOW = re.compile(
    r"context[ _](length|window|size)|maximum context|exceeds? the (available )?context|"
    r"too many tokens|prompt is too long|exceed_context",
    re.IGNORECASE,
)
_MENTIONS_N = re.compile(r"(?<![\w.-])['\"`]?n['\"`]?(?![\w-])")
_MENTIONS_LOGPROBS = re.compile(r"logprob", re.IGNORECASE)


class Refused(Exception):
    """The server refused a request because of a parameter we can do without."""

    def __init__(self, param: str, error: Exception) -> None:
        super().__init__(param)
        self.param = param
        self.error = error  # the typed error to raise if there is nothing to fall back from


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """How often to try, how long to pause, and what to name in the errors.

    ``url``, ``model`` and the timeouts only word the messages.
    """

    url: str
    model: str
    attempts: int
    backoff_s: float
    max_backoff_s: float
    timeout_s: float
    total_timeout_s: float | None = None


def with_retries(
    call: Callable[[], T],
    policy: RetryPolicy,
    *,
    sleep: Callable[[float], None],
    rng: random.Random,
    refusable: bool = False,
    keep_going: Callable[[], bool] = lambda: True,
) -> T:
    """Run ``call``, retrying transient failures with backoff; raise a typed error at the end.

    ``keep_going`` is asked before each retry: a caller with an overall deadline stops early.
    """
    import openai

    failure: Exception | None = None
    attempt = 0
    for attempt in range(policy.attempts):  # noqa: B007 - the count is reported
        if attempt:
            sleep(_delay(policy, attempt - 1, failure, rng))
        try:
            return call()
        except (openai.APIConnectionError, openai.RateLimitError) as exc:
            failure = exc
        except openai.APIStatusError as exc:
            if exc.status_code in (408, 409) or exc.status_code >= 500:
                failure = exc
            else:
                raise status_error(exc, policy, refusable) from exc
        if not keep_going():
            break
    if failure is None:  # attempts < 1: nothing was tried
        raise LLMConfigError(f"no attempt allowed for {policy.url} (attempts must be >= 1)")
    raise exhausted_error(failure, policy, attempt + 1) from failure


def _delay(
    policy: RetryPolicy, attempt: int, failure: Exception | None, rng: random.Random
) -> float:
    """Wait as the server asks (Retry-After), else exponentially with jitter."""
    response = getattr(failure, "response", None)
    headers = getattr(response, "headers", None) or {}
    for name, scale in (("retry-after-ms", 0.001), ("retry-after", 1.0)):
        value = headers.get(name) if hasattr(headers, "get") else None
        if value is not None:
            try:
                return min(max(float(value) * scale, 0.0), policy.max_backoff_s)
            except ValueError:
                pass
    base = policy.backoff_s * float(1 << attempt)
    return min(base * (0.5 + rng.random()), policy.max_backoff_s)


def exhausted_error(failure: Exception, policy: RetryPolicy, attempts: int) -> Exception:
    """Return the error for a call that kept failing transiently."""
    import openai

    url = policy.url
    if isinstance(failure, openai.APITimeoutError):
        total = f", at most {policy.total_timeout_s:g} s in all" if policy.total_timeout_s else ""
        return LLMConnectionError(
            f"the model server at {url} did not answer within {policy.timeout_s:g} s "
            f"({attempts} attempts{total}): raise the timeouts "
            "(--llm 'openai:MODEL?timeout=300&total_timeout=900') or check the server"
        )
    if isinstance(failure, openai.APIConnectionError):
        return LLMConnectionError(
            f"cannot reach the model server at {url} ({attempts} attempts: {failure}"
            f"{_root_cause(failure)}): start it, or fix --llm-base-url / OPENAI_BASE_URL"
        )
    status = getattr(failure, "status_code", "?")
    return LLMConnectionError(
        f"the model server at {url} kept answering HTTP {status} ({attempts} attempts): "
        f"{server_message(failure)}"
    )


def status_error(exc: Any, policy: RetryPolicy, refusable: bool) -> Exception:
    """Map a non-retryable HTTP error onto a typed error (or a refusal to fall back from)."""
    import openai

    url, model, message = policy.url, policy.model, server_message(exc)
    if isinstance(exc, openai.AuthenticationError | openai.PermissionDeniedError):
        return LLMConfigError(
            f"the model server at {url} refused the API key (HTTP {exc.status_code}: "
            f"{message}): set OPENAI_API_KEY to a valid key"
        )
    if isinstance(exc, openai.NotFoundError):
        return LLMConfigError(
            f"the server at {url} does not know model {model!r} or has no such endpoint "
            f"(HTTP 404: {message}): fix --llm openai:MODEL, or the base URL "
            "(it often ends in /v1)"
        )
    if exc.status_code in (400, 413, 422):
        if _OVERFLOW.search(message):
            return ContextOverflowError(
                f"{model} at {url}: the prompt plus max_tokens exceed the model's context "
                f"({message}): shorten the prompt or lower --max-tokens"
            )
        rejected = LLMConfigError(
            f"the server at {url} rejected the request for {model}: {message}"
        )
        rejected.__cause__ = exc
        refused = _refused_param(_error_param(exc), message) if refusable else None
        if refused is not None:
            return Refused(refused, rejected)
        return rejected
    return LLMResponseError(
        f"the server at {url} answered HTTP {exc.status_code} for {model}: {message}"
    )


def _refused_param(param: str | None, message: str) -> str | None:
    """Name the parameter a 400 blames, if it is one we can do without ("n" or "logprobs")."""
    if param == "n":
        return "n"
    if (param or "").endswith("logprobs") or _MENTIONS_LOGPROBS.search(message):
        return "logprobs"
    if param is None and _MENTIONS_N.search(message):
        return "n"
    return None


def _error_body(exc: Any) -> Mapping[str, Any]:
    body = getattr(exc, "body", None)
    if isinstance(body, Mapping) and isinstance(body.get("error"), Mapping):
        return body["error"]  # type: ignore[no-any-return]
    return body if isinstance(body, Mapping) else {}


def _error_param(exc: Any) -> str | None:
    param = _error_body(exc).get("param")
    return param if isinstance(param, str) else None


def server_message(exc: Any) -> str:
    """Return the server's own error message, else the exception's text."""
    message = _error_body(exc).get("message")
    if isinstance(message, str) and message:
        return message
    return str(getattr(exc, "message", exc))


def _root_cause(exc: BaseException) -> str:
    """Return ``": <innermost cause>"``: the SDK's "Connection error." hides "refused"."""
    seen: set[int] = set()
    inner = exc
    while inner.__cause__ is not None and id(inner.__cause__) not in seen:
        seen.add(id(inner))
        inner = inner.__cause__
    text = str(inner).strip()
    return f": {text}" if inner is not exc and text and text != str(exc) else ""
