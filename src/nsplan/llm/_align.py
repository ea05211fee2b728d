"""Turn a server's token list into tokens whose character offsets tile the sample text.

Servers report tokens as strings, as UTF-8 byte lists, or both, and the strings do not always
spell the text they return (a stop string held back, leading space stripped, a multi-byte
character split across tokens). This module reconciles the two so that span log-probabilities
can be computed from character offsets alone.
"""

from __future__ import annotations

import codecs
import difflib
from collections.abc import Sequence
from dataclasses import dataclass

from nsplan.llm.types import Token


@dataclass(frozen=True, slots=True)
class RawToken:
    """A token as a server reported it: text, optional UTF-8 bytes, log-probability."""

    text: str
    logprob: float
    data: bytes | None = None


def _piece_texts(raw: Sequence[RawToken]) -> list[str]:
    """Decode each token's bytes incrementally, so a split character lands on one token."""
    if not raw or any(t.data is None for t in raw):
        return [t.text for t in raw]
    decoder = codecs.getincrementaldecoder("utf-8")(errors="replace")
    pieces = [decoder.decode(t.data or b"") for t in raw]
    pieces[-1] += decoder.decode(b"", final=True)
    return pieces


def align_tokens(text: str, raw: Sequence[RawToken]) -> tuple[tuple[Token, ...], bool]:
    """Return tokens tiling ``text`` exactly, and whether the alignment was exact.

    Exact when the decoded token pieces concatenate to ``text``. Otherwise each piece boundary
    is carried over to ``text`` through a character diff, which keeps offsets monotone and
    contiguous; the caller records that as an approximate alignment.
    """
    if not raw:
        return (), True
    pieces = _piece_texts(raw)
    joined = "".join(pieces)
    if joined != text and all(t.data is not None for t in raw):
        # The byte form can disagree with the text where the string form does not.
        string_pieces = [t.text for t in raw]
        if "".join(string_pieces) == text:
            pieces, joined = string_pieces, text
    bounds = [0]
    for p in pieces:
        bounds.append(bounds[-1] + len(p))
    exact = joined == text
    if not exact:
        mapping = _position_map(joined, text)
        bounds = [mapping[b] for b in bounds]
        bounds[0], bounds[-1] = 0, len(text)
    tokens = tuple(
        Token(text[bounds[i] : bounds[i + 1]], raw[i].logprob, bounds[i]) for i in range(len(raw))
    )
    return tokens, exact


def _position_map(source: str, target: str) -> list[int]:
    """Map each position 0..len(source) in ``source`` to a position in ``target``, monotonely.

    Positions inside matched blocks map one to one; positions in unmatched stretches map to the
    start of the next matched block in ``target``.
    """
    matcher = difflib.SequenceMatcher(None, source, target, autojunk=False)
    mapping = [0] * (len(source) + 1)
    prev_src = 0
    for block in matcher.get_matching_blocks():  # ends with a (len, len, 0) sentinel
        for p in range(prev_src, block.a):
            mapping[p] = block.b
        for k in range(block.size):
            mapping[block.a + k] = block.b + k
        prev_src = block.a + block.size
    mapping[len(source)] = len(target)
    for p in range(1, len(mapping)):  # guard monotonicity at block seams
        mapping[p] = max(mapping[p], mapping[p - 1])
    return mapping
