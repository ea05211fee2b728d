"""The request side of the language-model interface: messages, images, deadlines, progress.

Everything here is a frozen dataclass with tuple fields, so a request can be hashed into a
cache key and shared between threads without copying.
"""

from __future__ import annotations

import base64
import hashlib
import math
import mimetypes
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from nsplan.errors import ConfigError

__all__ = [
    "ChatMessage",
    "Deadline",
    "Image",
    "LLMRequest",
    "Progress",
    "ProgressCallback",
    "sample_seed",
]

_ROLES = frozenset({"system", "user", "assistant"})


@dataclass(frozen=True, slots=True)
class Image:
    """An image attached to a chat message, for multimodal models."""

    data: bytes
    mime_type: str = "image/png"

    @classmethod
    def from_path(cls, path: str | Path) -> Image:
        """Read an image file, guessing its MIME type from the suffix."""
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ConfigError(f"cannot read image {p}: {exc.strerror or exc}") from exc
        mime = mimetypes.guess_type(p.name)[0] or "application/octet-stream"
        return cls(data=data, mime_type=mime)

    @property
    def digest(self) -> str:
        """Return a sha256 of the bytes: cache keys hold this, not the whole image."""
        return hashlib.sha256(self.data).hexdigest()

    def data_url(self) -> str:
        """Return the image as a ``data:`` URL, the form OpenAI-style servers accept."""
        return f"data:{self.mime_type};base64,{base64.b64encode(self.data).decode('ascii')}"


@dataclass(frozen=True, slots=True)
class ChatMessage:
    """One chat turn; ``images`` are sent after the text for multimodal models."""

    role: str
    content: str
    images: tuple[Image, ...] = ()

    def __post_init__(self) -> None:
        if self.role not in _ROLES:
            raise ConfigError(f"chat role must be one of {sorted(_ROLES)}, not {self.role!r}")

    def to_openai(self) -> dict[str, Any]:
        """Return the OpenAI wire form: plain content, or text and image parts."""
        if not self.images:
            return {"role": self.role, "content": self.content}
        parts: list[dict[str, Any]] = [{"type": "text", "text": self.content}]
        parts.extend(
            {"type": "image_url", "image_url": {"url": im.data_url()}} for im in self.images
        )
        return {"role": self.role, "content": parts}

    def cache_form(self) -> dict[str, Any]:
        """Return a JSON-able form naming images by digest, for hashing."""
        form: dict[str, Any] = {"role": self.role, "content": self.content}
        if self.images:
            form["images"] = [f"{im.mime_type}:{im.digest}" for im in self.images]
        return form


@dataclass(frozen=True, slots=True)
class Deadline:
    """A point in time (a ``time.monotonic()`` value) by which a run must be done.

    A point rather than a duration, so that it passes unchanged through wrappers, retries and
    stages, each of which would otherwise have to subtract what it spent. ``limit_s`` is the
    limit the deadline was made from, kept for messages ("time limit of 30 s reached").
    """

    at: float
    limit_s: float

    @classmethod
    def after(cls, seconds: float, *, now: float | None = None) -> Deadline:
        """Return the deadline ``seconds`` from ``now`` (default: ``time.monotonic()``)."""
        if not (math.isfinite(seconds) and seconds > 0):
            raise ConfigError(f"a time limit must be a positive number of seconds, not {seconds}")
        start = time.monotonic() if now is None else now
        return cls(start + seconds, seconds)

    def remaining(self, now: float | None = None) -> float:
        """Return the seconds left (negative once passed)."""
        return self.at - (time.monotonic() if now is None else now)

    def passed(self, now: float | None = None) -> bool:
        """Return True once the deadline is reached."""
        return self.remaining(now) <= 0.0

    def earlier(self, other: Deadline | None) -> Deadline:
        """Return whichever of the two deadlines comes first."""
        return self if other is None or self.at <= other.at else other


@dataclass(frozen=True, slots=True)
class Progress:
    """How far a model call has got, reported while it runs (for a display, never a record).

    ``tokens`` counts the tokens generated so far by the call (over all its samples);
    ``prompt_done`` of ``prompt_total`` prompt tokens are read (both 0 when the backend does
    not say). ``stage`` is the ledger stage the call is booked to ("" when not metered).
    """

    stage: str
    tokens: int
    samples_done: int = 0
    samples: int = 1
    prompt_done: int = 0
    prompt_total: int = 0


class ProgressCallback(Protocol):
    """Receives Progress while a model call runs; called from the generating thread.

    It is called up to once per generated token, so it must be cheap: a display keeps the
    latest value and redraws on its own schedule. What it raises stops the generation and is
    raised again by ``complete``.
    """

    def __call__(self, progress: Progress) -> None: ...


@dataclass(frozen=True, slots=True)
class LLMRequest:
    """One model call: either chat ``messages`` or a raw ``prompt``, and how to sample.

    Sample ``i`` of a request is drawn with the seed ``sample_seed(seed, i)``, so sample ``i``
    does not depend on ``n``: asking for 5 samples after asking for 3 reuses the first 3 from
    the cache. ``first_sample`` lets the cache ask a backend for samples ``k..k+n-1`` only.
    """

    messages: tuple[ChatMessage, ...] = ()
    prompt: str | None = None
    n: int = 1
    temperature: float = 1.0
    top_p: float = 1.0
    seed: int | None = 0
    max_tokens: int = 256
    stop: tuple[str, ...] = ()
    first_sample: int = 0
    #: A GBNF grammar (llama.cpp's format) the sample must follow, or None. Backends that
    #: honour grammars apply it; the others drop it and record ``Fallback.NO_GRAMMAR``.
    grammar: str | None = None
    # How long the call may take and who watches it: they shape when a sample ends, not its
    # distribution, so they are left out of equality, the hash and ``cache_form`` (a cache hit
    # answers whatever the deadline). A sample the deadline cut ends with FinishReason.TIME.
    #: Stop generating when this passes; samples not started by then come back empty.
    deadline: Deadline | None = field(default=None, compare=False)
    #: Called while the call runs (backends that cannot report progress never call it).
    progress: ProgressCallback | None = field(default=None, compare=False)
    #: The ledger stage this call is booked to; set by MeteredModel, shown by progress displays.
    stage: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if (self.prompt is None) == (not self.messages):
            raise ConfigError("a request needs exactly one of chat messages or a raw prompt")
        if isinstance(self.messages, list) or isinstance(self.stop, list):
            raise ConfigError("messages and stop must be tuples (requests are hashable values)")
        if self.n < 1:
            raise ConfigError(f"n must be at least 1, not {self.n}")
        if self.first_sample < 0:
            raise ConfigError(f"first_sample must be >= 0, not {self.first_sample}")
        if not (math.isfinite(self.temperature) and 0.0 <= self.temperature <= 10.0):
            raise ConfigError(f"temperature must be in [0, 10], not {self.temperature}")
        if not (math.isfinite(self.top_p) and 0.0 < self.top_p <= 1.0):
            raise ConfigError(f"top_p must be in (0, 1], not {self.top_p}")
        if self.max_tokens < 1:
            raise ConfigError(f"max_tokens must be at least 1, not {self.max_tokens}")
        if any(not s for s in self.stop):
            raise ConfigError("stop strings must be non-empty")
        if self.grammar is not None and not self.grammar.strip():
            raise ConfigError("a grammar must be non-empty GBNF text (or None)")
        if self.deadline is not None and not isinstance(self.deadline, Deadline):
            raise ConfigError("deadline must be a Deadline (e.g. Deadline.after(30)) or None")
        if self.progress is not None and not callable(self.progress):
            raise ConfigError("progress must be a callable taking a Progress, or None")

    @property
    def is_chat(self) -> bool:
        """Return True for a chat request, False for a raw-prompt completion."""
        return self.prompt is None

    @property
    def images(self) -> tuple[Image, ...]:
        """Return every image attached to any message."""
        return tuple(im for m in self.messages for im in m.images)

    @property
    def sample_indices(self) -> range:
        """Return the global indices of the samples this request asks for."""
        return range(self.first_sample, self.first_sample + self.n)

    def with_samples(self, first_sample: int, n: int) -> LLMRequest:
        """Return the same request asking for samples ``first_sample .. first_sample+n-1``."""
        return replace(self, first_sample=first_sample, n=n)

    def cache_form(self) -> dict[str, Any]:
        """Return every field that shapes a sample's distribution, as JSON-able data.

        ``n`` and ``first_sample`` are left out on purpose: the sample index is hashed
        separately, and the samples of a request are independent draws. ``deadline``,
        ``progress`` and ``stage`` are left out too: they do not change what a finished sample
        looks like, and a sample the deadline cut is never stored.
        """
        form: dict[str, Any] = {
            "kind": "chat" if self.is_chat else "prompt",
            "messages": [m.cache_form() for m in self.messages],
            "prompt": self.prompt,
            "temperature": self.temperature,
            "top_p": self.top_p,
            "seed": self.seed,
            "max_tokens": self.max_tokens,
            "stop": list(self.stop),
        }
        # Only present when set, so that keys of unconstrained requests stay as they were.
        if self.grammar is not None:
            form["grammar"] = self.grammar
        return form


def sample_seed(seed: int | None, index: int) -> int | None:
    """Derive sample ``index``'s seed from the request seed; None stays unseeded.

    A hash rather than ``seed + index`` so that sample 1 of seed 0 is not sample 0 of seed 1.
    Kept below 2**31 because some servers reject seeds that do not fit a signed int32.
    """
    if seed is None:
        return None
    digest = hashlib.sha256(f"nsplan-sample:{seed}:{index}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF
