"""Log-probabilities of character spans of a sample: how an action line gets its weight.

A line such as ``(unstack c a)`` rarely starts or ends on a token boundary, so a span's weight
is the sum over every token that overlaps it. A token with empty text (the first bytes of a
character split across tokens) counts with the character it leads into.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from nsplan.errors import ConfigError, LogprobsUnavailableError
from nsplan.llm.types import Sample, Token

__all__ = [
    "LineLogprob",
    "frequency_logweights",
    "line_logprobs",
    "span_logprob",
    "span_tokens",
]


@dataclass(frozen=True, slots=True)
class LineLogprob:
    """One line of a sample with the summed log-probability of the tokens covering it.

    ``start``/``end`` delimit the line without its newline (and, by default, without leading
    and trailing whitespace), so ``sample.text[start:end] == text``.
    """

    index: int
    text: str
    start: int
    end: int
    logprob: float
    n_tokens: int


def _overlaps(token: Token, start: int, end: int) -> bool:
    if token.text:
        return token.offset < end and token.end > start
    return start <= token.offset < end


def span_tokens(sample: Sample, start: int, end: int) -> tuple[Token, ...]:
    """Return the tokens of ``sample`` that cover any character of ``text[start:end]``."""
    if not 0 <= start <= end <= len(sample.text):
        raise ConfigError(f"span [{start}, {end}) is outside a text of {len(sample.text)} chars")
    if not sample.has_logprobs:
        raise LogprobsUnavailableError(
            f"sample {sample.index} has no log-probabilities (the backend fell back to "
            "sampling without them); weigh actions by frequency_logweights instead"
        )
    return tuple(t for t in sample.tokens if _overlaps(t, start, end))


def span_logprob(sample: Sample, start: int, end: int) -> float:
    """Return the summed log-probability of the tokens covering ``text[start:end]``.

    An empty span covers no token and has log-probability 0.
    """
    return math.fsum(t.logprob for t in span_tokens(sample, start, end))


def line_logprobs(sample: Sample, *, strip: bool = True) -> tuple[LineLogprob, ...]:
    """Return every non-empty line of ``sample`` with its log-probability.

    With ``strip`` the span of a line excludes surrounding whitespace, so that a token made of
    a newline alone does not count against the line before it.
    """
    lines: list[LineLogprob] = []
    pos = 0
    for index, raw in enumerate(sample.text.split("\n")):
        start, end = pos, pos + len(raw)
        pos = end + 1
        if strip:
            start += len(raw) - len(raw.lstrip())
            end -= len(raw) - len(raw.rstrip())
        if start >= end:
            continue
        toks = span_tokens(sample, start, end)
        lines.append(
            LineLogprob(
                index=index,
                text=sample.text[start:end],
                start=start,
                end=end,
                logprob=math.fsum(t.logprob for t in toks),
                n_tokens=len(toks),
            )
        )
    return tuple(lines)


def frequency_logweights(
    samples: Iterable[Sample],
    extract: Callable[[str], Iterable[str]] | None = None,
) -> dict[str, float]:
    """Return, for each item, the log of the fraction of samples that contain it.

    The fallback weight when a server gives no log-probabilities: an action proposed by 3 of
    10 samples weighs log(0.3). ``extract`` lists the items of a sample text (default: its
    stripped non-empty lines); an item counts once per sample.
    """
    pick = extract if extract is not None else _stripped_lines
    counts: Counter[str] = Counter()
    total = 0
    for sample in samples:
        total += 1
        counts.update(set(pick(sample.text)))
    if total == 0:
        return {}
    return {item: math.log(c / total) for item, c in counts.items()}


def _stripped_lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip()]
