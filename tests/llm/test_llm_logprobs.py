"""Span and line log-probabilities, and the token alignment they rest on."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nsplan.errors import ConfigError, LogprobsUnavailableError
from nsplan.llm import (
    Fallback,
    FinishReason,
    Sample,
    Usage,
    frequency_logweights,
    line_logprobs,
    span_logprob,
    span_tokens,
)
from nsplan.llm._align import RawToken, align_tokens
from nsplan.llm._reply import ParsedChoice, build_sample


def _sample(pieces: list[tuple[str, float]], text: str | None = None) -> Sample:
    raw = tuple(RawToken(t, lp) for t, lp in pieces)
    text = "".join(t for t, _ in pieces) if text is None else text
    return build_sample(ParsedChoice(0, text, raw, FinishReason.STOP), 0, Usage())


def _assert_tiles(sample: Sample) -> None:
    pos = 0
    for token in sample.tokens:
        assert token.offset == pos
        assert sample.text[token.offset : token.end] == token.text
        pos = token.end
    assert pos == len(sample.text)


PLAN = [
    ("(", -0.1),
    ("unstack", -0.2),
    (" c", -0.3),
    (" a", -0.4),
    (")\n", -0.5),
    ("(put", -1.0),
    ("-down", -1.5),
    (" c", -2.0),
    (")", -2.5),
]


def test_span_sums_tokens_overlapping_the_span() -> None:
    """A span's log-probability sums every token that covers any of its characters."""
    sample = _sample(PLAN)
    assert sample.text == "(unstack c a)\n(put-down c)"
    _assert_tiles(sample)
    # "unstack c" overlaps tokens 'unstack' and ' c'.
    start = sample.text.index("unstack")
    assert span_logprob(sample, start, start + len("unstack c")) == pytest.approx(-0.5)
    assert span_logprob(sample, 0, 0) == 0.0
    assert span_logprob(sample, 0, len(sample.text)) == pytest.approx(sample.logprob)


def test_line_logprobs_weigh_each_action_line() -> None:
    """Each line gets the tokens covering it; a token spanning ')\\n' counts for its line."""
    lines = line_logprobs(_sample(PLAN))
    assert [line.text for line in lines] == ["(unstack c a)", "(put-down c)"]
    assert lines[0].logprob == pytest.approx(-1.5)
    assert lines[1].logprob == pytest.approx(-7.0)
    assert lines[1].n_tokens == 4


def test_line_logprobs_skip_blank_lines_and_strip() -> None:
    """Blank lines are skipped; surrounding spaces are not part of a line's span."""
    sample = _sample([("  (a)", -1.0), ("\n", -0.5), ("\n", -0.25), ("(b)  ", -2.0)])
    lines = line_logprobs(sample)
    assert [(ln.index, ln.text) for ln in lines] == [(0, "(a)"), (2, "(b)")]
    assert [ln.logprob for ln in lines] == [-1.0, -2.0]
    unstripped = line_logprobs(sample, strip=False)
    assert unstripped[0].text == "  (a)"


def test_out_of_range_span_is_a_config_error() -> None:
    """Spans outside the text are refused."""
    with pytest.raises(ConfigError):
        span_logprob(_sample(PLAN), 3, 999)


def test_sample_without_logprobs_refuses_spans() -> None:
    """Asking a no-logprobs sample for a span raises LogprobsUnavailableError."""
    sample = build_sample(ParsedChoice(0, "(a)", None, FinishReason.STOP), 0, Usage())
    assert sample.fallbacks == (Fallback.NO_LOGPROBS,)
    assert not sample.has_logprobs
    with pytest.raises(LogprobsUnavailableError):
        line_logprobs(sample)


def test_split_multibyte_character_lands_on_one_token() -> None:
    """Bytes of 'é' split over two tokens: the first is empty and counts with the character."""
    raw = (
        RawToken("caf", -1.0, b"caf"),
        RawToken("", -0.5, b"\xc3"),
        RawToken("", -0.25, b"\xa9!"),
    )
    tokens, exact = align_tokens("café!", raw)
    assert exact
    assert [(t.text, t.offset) for t in tokens] == [("caf", 0), ("", 3), ("é!", 3)]
    sample = Sample(0, "café!", tokens, FinishReason.STOP)
    assert span_logprob(sample, 3, 4) == pytest.approx(-0.75)  # 'é' costs both byte tokens
    assert span_tokens(sample, 0, 3) == (tokens[0],)


def test_text_differing_from_tokens_is_aligned_and_flagged() -> None:
    """A server that strips the leading space still gets tiled offsets, marked approximate."""
    sample = _sample([(" Hello", -1.0), (" world", -2.0)], text="Hello world")
    _assert_tiles(sample)
    assert [t.text for t in sample.tokens] == ["Hello", " world"]
    assert Fallback.APPROXIMATE_OFFSETS in sample.fallbacks


def test_extra_trailing_tokens_are_clipped() -> None:
    """Tokens beyond the returned text (a stop string cut off) end up empty at its end."""
    sample = _sample([("(a)", -1.0), ("\nST", -2.0), ("OP", -3.0)], text="(a)")
    _assert_tiles(sample)
    assert sample.tokens[0].text == "(a)"


@given(
    st.lists(st.text(min_size=0, max_size=4), min_size=1, max_size=12),
    st.text(max_size=30),
)
def test_alignment_always_tiles_the_text(pieces: list[str], text: str) -> None:
    """Whatever the server's pieces and text, the tokens tile the text exactly."""
    raw = [RawToken(p, -1.0) for p in pieces]
    tokens, exact = align_tokens(text, raw)
    assert len(tokens) == len(raw)
    pos = 0
    for token in tokens:
        assert token.offset == pos and text[token.offset : token.end] == token.text
        pos = token.end
    assert pos == len(text)
    assert exact == ("".join(pieces) == text)


@given(st.lists(st.text(min_size=1, max_size=3), min_size=1, max_size=10))
def test_byte_pieces_tile_their_decoded_text(pieces: list[str]) -> None:
    """Splitting the UTF-8 bytes anywhere still reproduces the text exactly."""
    text = "".join(pieces)
    data = text.encode()
    cuts = sorted({len(p.encode()) for p in pieces} | {0, len(data)})
    raw = [RawToken("?", -0.5, data[a:b]) for a, b in zip(cuts, cuts[1:], strict=False)]
    tokens, exact = align_tokens(text, raw)
    assert exact
    assert "".join(t.text for t in tokens) == text


def test_frequency_weights_are_log_fractions_of_samples() -> None:
    """Without logprobs an action weighs log(fraction of samples proposing it)."""
    texts = ["(a)\n(b)", "(a)\n(a)", "(c)", "(a)"]
    samples = [Sample(i, t, (), FinishReason.STOP) for i, t in enumerate(texts)]
    weights = frequency_logweights(samples)
    assert weights["(a)"] == pytest.approx(math.log(3 / 4))
    assert weights["(b)"] == pytest.approx(math.log(1 / 4))
    assert frequency_logweights([]) == {}
