"""Read OpenAI-shaped replies (from llama.cpp in-process or any HTTP server) into samples.

Both the embedded backend and the OpenAI-compatible backend receive the same JSON shapes, so
the checks that turn a malformed reply into a typed error live here once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from nsplan.errors import LLMResponseError
from nsplan.llm._align import RawToken, align_tokens
from nsplan.llm.types import Fallback, FinishReason, Sample, Token, Usage

# A server rounding a certain token's log-probability may report a tiny positive number.
_LOGPROB_SLACK = 1e-4


@dataclass(frozen=True, slots=True)
class ParsedChoice:
    """One choice of a reply: its text, its tokens if the server sent them, its finish."""

    index: int
    text: str
    tokens: tuple[RawToken, ...] | None
    finish_reason: FinishReason


def reply_choices(reply: object, *, chat: bool, source: str) -> list[ParsedChoice]:
    """Return the parsed choices of a reply, in the server's index order."""
    if not isinstance(reply, Mapping):
        raise LLMResponseError(f"{source}: reply is not a JSON object: {_preview(reply)}")
    choices = reply.get("choices")
    if not isinstance(choices, list) or not choices:
        raise LLMResponseError(f"{source}: reply has no 'choices' list: {_preview(reply)}")
    parsed = [_choice(c, i, chat=chat, source=source) for i, c in enumerate(choices)]
    return sorted(parsed, key=lambda c: c.index)


def reply_usage(reply: Mapping[str, Any]) -> tuple[int | None, int | None]:
    """Return (prompt_tokens, completion_tokens) from a reply's usage, None where absent."""
    usage = reply.get("usage")
    if not isinstance(usage, Mapping):
        return None, None
    return _opt_int(usage.get("prompt_tokens")), _opt_int(usage.get("completion_tokens"))


def _opt_int(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else None


def _choice(choice: object, position: int, *, chat: bool, source: str) -> ParsedChoice:
    if not isinstance(choice, Mapping):
        raise LLMResponseError(f"{source}: choice {position} is not an object")
    if chat:
        message = choice.get("message")
        if not isinstance(message, Mapping):
            raise LLMResponseError(f"{source}: chat choice {position} has no 'message'")
        text = message.get("content")
        text = "" if text is None else text  # refusals and tool calls carry no content
    else:
        text = choice.get("text")
    if not isinstance(text, str):
        raise LLMResponseError(f"{source}: choice {position} has no text")
    index = choice.get("index", position)
    if not isinstance(index, int):
        raise LLMResponseError(f"{source}: choice {position} has a non-integer index")
    tokens = _tokens(choice.get("logprobs"), position, source)
    return ParsedChoice(index, text, tokens, FinishReason.parse(choice.get("finish_reason")))


def _tokens(logprobs: object, position: int, source: str) -> tuple[RawToken, ...] | None:
    """Read either the chat ``content`` list or the legacy completions arrays."""
    if logprobs is None:
        return None
    if not isinstance(logprobs, Mapping):
        raise LLMResponseError(f"{source}: choice {position} has malformed logprobs")
    content = logprobs.get("content")
    if isinstance(content, list):
        return tuple(_content_token(t, position, source) for t in content)
    tokens, values = logprobs.get("tokens"), logprobs.get("token_logprobs")
    if isinstance(tokens, list) and isinstance(values, list) and len(tokens) == len(values):
        return tuple(
            RawToken(_str(t, position, source), _logprob(v, position, source))
            for t, v in zip(tokens, values, strict=True)
        )
    if content is None and tokens is None:
        return None
    raise LLMResponseError(f"{source}: choice {position} has logprobs in an unknown shape")


def _content_token(entry: object, position: int, source: str) -> RawToken:
    if not isinstance(entry, Mapping):
        raise LLMResponseError(f"{source}: choice {position} has a malformed logprob entry")
    data = entry.get("bytes")
    raw: bytes | None = None
    if isinstance(data, list):
        try:
            raw = bytes(data)
        except (TypeError, ValueError) as exc:
            raise LLMResponseError(f"{source}: choice {position}: bad token bytes") from exc
    return RawToken(
        _str(entry.get("token"), position, source),
        _logprob(entry.get("logprob"), position, source),
        raw,
    )


def _str(value: object, position: int, source: str) -> str:
    if not isinstance(value, str):
        raise LLMResponseError(f"{source}: choice {position} has a token that is not a string")
    return value


def _logprob(value: object, position: int, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise LLMResponseError(f"{source}: choice {position} has a non-numeric log-probability")
    lp = float(value)
    if math.isnan(lp) or lp > _LOGPROB_SLACK:
        raise LLMResponseError(f"{source}: choice {position} has log-probability {lp} (> 0)")
    return min(lp, 0.0)


def build_sample(
    choice: ParsedChoice,
    index: int,
    usage: Usage,
    *,
    fallbacks: Sequence[Fallback] = (),
) -> Sample:
    """Turn a parsed choice into a Sample with tiled tokens and honest fallbacks."""
    found = list(fallbacks)
    if choice.tokens is None:
        tokens: tuple[Token, ...] = ()
        if choice.text:
            found.append(Fallback.NO_LOGPROBS)
    else:
        tokens, exact = align_tokens(choice.text, choice.tokens)
        if not exact:
            found.append(Fallback.APPROXIMATE_OFFSETS)
        if not tokens and choice.text:
            found.append(Fallback.NO_LOGPROBS)
    ordered = tuple(f for f in Fallback if f in found)
    return Sample(index, choice.text, tokens, choice.finish_reason, usage, ordered)


def _preview(value: object, limit: int = 200) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."
