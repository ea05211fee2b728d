"""The decoding loop of the hf backend: sampling on NumPy logits, tokens, stop strings.

The loop takes the model as a step function (ids in, next-token logits out), so the sampling
logic is tested without torch; log-probabilities are a log-softmax at temperature 1, the
same quantity llama.cpp and OpenAI report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nsplan.llm._align import RawToken
from nsplan.llm.types import FinishReason

__all__ = ["Decoded", "decode", "detokenizer"]

# Prompt tokens decoded before the sample's own, so that a tokenizer which drops the leading
# space of a text (SentencePiece's Metaspace) keeps the space the sample starts with.
_ANCHOR_TOKENS = 4


@dataclass(frozen=True, slots=True)
class Decoded:
    """One decoded sample: its text, its tokens and why it ended."""

    text: str
    tokens: tuple[RawToken, ...]
    finish_reason: FinishReason


def _log_softmax(logits: np.ndarray) -> np.ndarray:
    shifted = logits.astype(np.float64) - np.max(logits)
    return np.asarray(shifted - np.log(np.sum(np.exp(shifted))))


def _choose(logits: np.ndarray, temperature: float, top_p: float, rng: np.random.Generator) -> int:
    """Pick the next token: greedy at temperature 0, else temperature then nucleus (top_p)."""
    if temperature == 0.0:
        return int(np.argmax(logits))
    probs = np.exp(_log_softmax(logits / temperature))
    if top_p < 1.0:
        order = np.argsort(-probs, kind="stable")
        cumulative = np.cumsum(probs[order])
        keep = order[: int(np.searchsorted(cumulative, top_p) + 1)]
        mask = np.zeros_like(probs)
        mask[keep] = probs[keep]
        probs = mask
    probs = probs / probs.sum()
    return int(rng.choice(len(probs), p=probs))


def decode(
    step: Callable[[Sequence[int]], np.ndarray],
    prompt_ids: Sequence[int],
    detokenize: Callable[[Sequence[int]], str],
    *,
    max_tokens: int,
    temperature: float,
    top_p: float,
    rng: np.random.Generator,
    eos_ids: frozenset[int],
    stop: Sequence[str] = (),
    out_of_time: Callable[[], bool] = lambda: False,
    on_token: Callable[[], None] = lambda: None,
) -> Decoded:
    """Sample one continuation.

    ``step(ids)`` feeds ``ids`` after everything fed before and returns the next-token logits.
    End-of-sequence tokens and stop strings end the sample and are not part of it, as with
    OpenAI-style servers. ``out_of_time()`` is asked before each token: True ends the sample
    there with ``FinishReason.TIME``. ``on_token()`` is called after each generated token.
    """
    logits = step(list(prompt_ids))
    generated: list[int] = []
    pieces: list[tuple[str, float]] = []
    shown = ""
    finish = FinishReason.LENGTH
    for _ in range(max_tokens):
        if out_of_time():
            finish = FinishReason.TIME  # ``shown`` ends at the last whole character
            break
        token = _choose(logits, temperature, top_p, rng)
        logprob = float(_log_softmax(logits)[token])
        if token in eos_ids:
            finish = FinishReason.STOP
            break
        generated.append(token)
        on_token()
        text = detokenize(generated)
        if text.endswith("\ufffd"):  # a character split across tokens: wait for its end
            pieces.append(("", logprob))
        else:
            pieces.append((text[len(shown) :], logprob))
            shown = text
        cut = _stop_at(shown, stop)
        if cut is not None:
            return Decoded(shown[:cut], _trim(pieces, cut), FinishReason.STOP)
        if len(generated) < max_tokens:
            logits = step([token])
    else:
        shown = detokenize(generated)
    return Decoded(shown, _trim(pieces, len(shown)), finish)


def _stop_at(text: str, stop: Sequence[str]) -> int | None:
    hits = [i for i in (text.find(s) for s in stop) if i >= 0]
    return min(hits) if hits else None


def _trim(pieces: Sequence[tuple[str, float]], length: int) -> tuple[RawToken, ...]:
    """Keep the tokens that make up the first ``length`` characters, cutting the last one."""
    kept: list[RawToken] = []
    pos = 0
    for text, logprob in pieces:
        if pos >= length and text:
            break
        piece = text[: max(0, length - pos)]
        kept.append(RawToken(piece, logprob))
        pos += len(text)
    return tuple(kept)


def detokenizer(tokenizer: Any, prompt_ids: Sequence[int]) -> Callable[[Sequence[int]], str]:
    """Return a function from generated ids to the text they add after the prompt.

    The ids are decoded after the last few prompt ids and the prompt part is cut off:
    SentencePiece-style tokenizers drop the leading space of a decoded text, so decoding the
    sample alone would lose the space a continuation starts with. Spaces are never "cleaned
    up", so that the text is what the tokens spell.
    """
    anchor = [int(i) for i in prompt_ids[-_ANCHOR_TOKENS:]]

    def text(ids: list[int]) -> str:
        return str(
            tokenizer.decode(ids, skip_special_tokens=True, clean_up_tokenization_spaces=False)
        )

    head = text(anchor)

    def detokenize(ids: Sequence[int]) -> str:
        full = text(anchor + list(ids))
        # A character split between the prompt and the sample changes the head: decode alone.
        return full[len(head) :] if full.startswith(head) else text(list(ids))

    return detokenize
