"""How to reach an OpenAI-compatible server: its URL, key, time limits, retries, grammar field.

Kept apart from the backend so that a spec can be read and checked (``nsplan.llm.spec``)
without importing the SDK client code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from nsplan.errors import ConfigError, LLMConfigError

__all__ = [
    "DEFAULT_CONNECT_TIMEOUT_S",
    "DEFAULT_OPENAI_BASE_URL",
    "DEFAULT_RETRIES",
    "DEFAULT_TIMEOUT_S",
    "DEFAULT_TOTAL_TIMEOUT_S",
    "GRAMMAR_FIELDS",
    "OpenAIConfig",
]

DEFAULT_OPENAI_BASE_URL = "https://api.openai.com/v1"
#: Seconds to wait for a reply, to connect, and for one request with all its retries.
DEFAULT_TIMEOUT_S = 60.0
DEFAULT_CONNECT_TIMEOUT_S = 10.0
DEFAULT_TOTAL_TIMEOUT_S = 150.0
DEFAULT_RETRIES = 2
#: grammar option -> the request body field that carries a GBNF grammar (None: not sent).
GRAMMAR_FIELDS: dict[str, str | None] = {"none": None, "llama": "grammar", "vllm": "guided_grammar"}


@dataclass(frozen=True, slots=True)
class OpenAIConfig:
    """Where the server is, how long to wait, and how often to retry.

    The defaults bound what a user waits for a server that accepts the connection and never
    answers: each attempt waits at most ``timeout_s`` (60 s) for the reply, at most
    ``max_retries`` (2) retries follow, and one request with its retries never takes longer
    than ``total_timeout_s`` (150 s). A server that is not there at all fails within
    ``connect_timeout_s`` (10 s) per attempt. Raise ``timeout`` for a slow model on a CPU
    server (``--llm 'openai:MODEL?timeout=300&total_timeout=900'``).
    """

    model: str
    base_url: str | None = None
    api_key: str | None = None
    timeout_s: float = DEFAULT_TIMEOUT_S
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S
    total_timeout_s: float = DEFAULT_TOTAL_TIMEOUT_S
    max_retries: int = DEFAULT_RETRIES
    backoff_s: float = 0.5
    max_backoff_s: float = 30.0
    context_size: int | None = None
    #: How to send a request's GBNF grammar: "llama" (llama.cpp's server: the ``grammar``
    #: body field), "vllm" (vLLM's ``guided_grammar``), or "none": drop it and mark every
    #: sample with ``Fallback.NO_GRAMMAR`` (the OpenAI API itself takes no grammar).
    grammar: str = "none"
    #: Let ``info()`` send a one-token, two-sample request to find out whether the server
    #: does n > 1 and log-probabilities. Off by default: on a paid API that call is billed.
    probe: bool = False

    def __post_init__(self) -> None:
        if not self.model:
            raise LLMConfigError("openai backend needs a model name: --llm openai:MODEL")
        for name, value in (
            ("timeout", self.timeout_s),
            ("connect_timeout", self.connect_timeout_s),
            ("total_timeout", self.total_timeout_s),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number of seconds, not {value}")
        if self.max_retries < 0:
            raise ConfigError(f"retries must be >= 0, not {self.max_retries}")
        if self.grammar not in GRAMMAR_FIELDS:
            known = ", ".join(GRAMMAR_FIELDS)
            raise LLMConfigError(f"grammar must be one of {known}, not {self.grammar!r}")

    @property
    def url(self) -> str:
        """Return the base URL in use (OpenAI's when none is given)."""
        return (self.base_url or DEFAULT_OPENAI_BASE_URL).rstrip("/")
