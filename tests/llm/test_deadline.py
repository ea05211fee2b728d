"""A request's deadline stops generation; a cut sample says so and is never cached as whole."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from llm.llm_stub import CountingModel, StubServer
from nsplan.errors import ConfigError
from nsplan.llm import (
    CachedModel,
    ChatMessage,
    Completion,
    Deadline,
    FinishReason,
    LLMCache,
    LLMRequest,
    Progress,
    Sample,
    Token,
    Usage,
    UsageLedger,
    WatchedModel,
    request_key,
)
from nsplan.llm.embedded import EmbeddedModel
from nsplan.llm.hf import decode
from nsplan.llm.openai_compat import OpenAICompatModel, OpenAIConfig

CHAT = (ChatMessage("user", "Write a very long story about a cat, chapter by chapter."),)


class _CutModel(CountingModel):
    """A fake model whose first ``cut`` calls come back cut by the deadline."""

    def __init__(self, cut: int = 1) -> None:
        super().__init__("cut")
        self.cut = cut

    def complete(self, request: Any) -> Any:
        done = super().complete(request)
        if len(self.calls) > self.cut:
            return done
        samples = tuple(
            dataclasses.replace(
                s, text=s.text[:3], tokens=s.tokens[:1], finish_reason=FinishReason.TIME
            )
            for s in done.samples
        )
        return Completion(samples, done.usage, done.model)


def test_deadline_values() -> None:
    """A deadline is a point in time: it passes, it knows its limit, the earlier of two wins."""
    d = Deadline.after(10.0, now=100.0)
    assert d.at == 110.0 and d.limit_s == 10.0
    assert d.remaining(now=104.0) == 6.0 and not d.passed(now=109.9) and d.passed(now=110.0)
    assert d.earlier(Deadline.after(5.0, now=100.0)).at == 105.0 and d.earlier(None) is d
    for bad in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(ConfigError):
            Deadline.after(bad)
    with pytest.raises(ConfigError, match="Deadline"):
        LLMRequest(prompt="x", deadline=5.0)  # type: ignore[arg-type]


def test_deadline_and_progress_are_not_part_of_the_cache_key() -> None:
    """The same request with or without a deadline is the same request to the cache."""
    model = CountingModel()
    plain = LLMRequest(messages=CHAT)
    watched = dataclasses.replace(plain, deadline=Deadline.after(5.0), progress=print, stage="s")
    assert request_key(model.identity, plain) == request_key(model.identity, watched)
    assert plain == watched and hash(plain) == hash(watched)


def test_a_time_cut_sample_is_not_replayed_as_complete(tmp_cache: str) -> None:
    """A sample cut by the deadline is not stored: the next call generates it in full."""
    inner = _CutModel(cut=1)
    model = CachedModel(inner, LLMCache(tmp_cache))
    request = LLMRequest(prompt="plan", n=2, temperature=0.7, deadline=Deadline.after(60.0))
    first = model.complete(request)
    assert all(s.timed_out for s in first.samples) and len(inner.calls) == 1
    assert model.cache is not None and model.cache.stats().samples == 0
    second = model.complete(dataclasses.replace(request, deadline=None))
    assert len(inner.calls) == 2, "the cut samples must not answer the second call"
    assert second.cached_samples == 0
    assert [s.finish_reason for s in second.samples] == [FinishReason.STOP] * 2
    third = model.complete(request)  # now whole samples are stored, and a deadline still hits
    assert len(inner.calls) == 2 and third.cached_samples == 2
    assert third.texts == second.texts
    model.close()


def test_the_store_itself_refuses_a_time_cut_sample(tmp_cache: str) -> None:
    """LLMCache.put skips TIME samples even when a caller hands them over."""
    model = CountingModel()
    request = LLMRequest(prompt="p")
    cut = Sample(0, "(def", (Token("(def", -0.1, 0),), FinishReason.TIME, Usage(3, 1, 0.1))
    with LLMCache(tmp_cache) as cache:
        assert cache.put(request_key(model.identity, request), model.identity, request, [cut]) == 0
        assert cache.stats().samples == 0


def test_watched_and_metered_models_label_and_bound_every_call() -> None:
    """WatchedModel adds the run's deadline (the earlier one wins) and progress; the ledger's
    meter adds its stage name, which a progress display shows."""
    inner = CountingModel()
    run_deadline = Deadline.after(30.0)
    events: list[Progress] = []
    model = UsageLedger().meter(
        WatchedModel(inner, deadline=run_deadline, progress=events.append), "decomposition"
    )
    model.complete(LLMRequest(prompt="a"))
    tighter = Deadline.after(1.0)
    model.complete(LLMRequest(prompt="b", deadline=tighter))
    first, second = inner.calls
    assert first.deadline is run_deadline and first.progress is not None
    assert first.stage == "decomposition"
    assert second.deadline is tighter


def test_hf_decoding_stops_when_out_of_time() -> None:
    """The hf decoding loop asks before each token and ends the sample with TIME."""
    vocab = ["a", "b", "c"]
    calls = [0]

    def step(ids: Any) -> np.ndarray:
        return np.array([0.0, 1.0, 0.5])

    def out_of_time() -> bool:
        calls[0] += 1
        return calls[0] > 4

    decoded = decode(
        step,
        [0],
        lambda ids: "".join(vocab[i] for i in ids),
        max_tokens=100,
        temperature=0.0,
        top_p=1.0,
        rng=np.random.default_rng(0),
        eos_ids=frozenset(),
        out_of_time=out_of_time,
    )
    assert decoded.finish_reason is FinishReason.TIME
    assert decoded.text == "bbbb" and len(decoded.tokens) == 4


def test_openai_waits_no_longer_than_the_deadline(stub: Callable[..., StubServer]) -> None:
    """A stalling server is waited for until the deadline, not the 5 s timeout: the call
    returns empty TIME samples (which no cache keeps) instead of a connection error."""
    pytest.importorskip("openai")  # imported now: its import time is not the backend's wait
    server = stub(delay_s=4.0)
    model = OpenAICompatModel(OpenAIConfig(model="m", base_url=server.url, timeout_s=5.0))
    request = LLMRequest(messages=CHAT, n=2, deadline=Deadline.after(0.6))
    start = time.monotonic()
    done = model.complete(request)
    took = time.monotonic() - start
    assert took < 1.5, f"waited {took:.2f} s for a 0.6 s deadline"
    assert [s.finish_reason for s in done.samples] == [FinishReason.TIME] * 2
    assert [s.index for s in done.samples] == [0, 1]
    model.close()


@pytest.mark.embedded
@pytest.mark.slow
def test_embedded_generation_is_stopped_at_the_deadline(embedded_model: EmbeddedModel) -> None:
    """llama.cpp stops generating at a 1 s deadline (not after max_tokens), says TIME, reports
    progress on the way, and frees its slot: the next request is answered at once."""
    events: list[Progress] = []
    request = LLMRequest(messages=CHAT, max_tokens=1500, temperature=0.0, progress=events.append)
    # Read the prompt once beforehand (llama.cpp keeps it), so that on a busy machine the
    # second all goes to generating tokens.
    embedded_model.complete(dataclasses.replace(request, max_tokens=1, progress=None))
    start = time.monotonic()
    done = embedded_model.complete(dataclasses.replace(request, deadline=Deadline.after(1.0)))
    took = time.monotonic() - start
    sample = done.samples[0]
    assert took < 4.0, f"a 1 s deadline took {took:.2f} s"  # 1500 tokens take > 15 s
    assert sample.finish_reason is FinishReason.TIME and sample.timed_out
    assert 0 < sample.usage.completion_tokens < 1500
    assert sample.text and "".join(t.text for t in sample.tokens) == sample.text
    assert events and events[-1].tokens == sample.usage.completion_tokens
    start = time.monotonic()
    embedded_model.complete(LLMRequest(messages=CHAT, max_tokens=2, temperature=0.0))
    assert time.monotonic() - start < 3.0, "the stopped generation still held the slot"


@pytest.mark.embedded
@pytest.mark.slow
def test_embedded_streamed_samples_match_unstreamed(embedded_model: EmbeddedModel) -> None:
    """A request that finishes before its deadline (streamed) gives the sample an unstreamed
    call gives: same text, finish reason and tokens with text, so cache hits stay honest."""
    for request in (
        LLMRequest(messages=CHAT, max_tokens=24, temperature=0.0),
        LLMRequest(prompt="Once upon a time", max_tokens=16, temperature=0.8, n=2, seed=3),
    ):
        plain = embedded_model.complete(request)
        streamed = embedded_model.complete(
            dataclasses.replace(request, deadline=Deadline.after(120.0))
        )
        for a, b in zip(plain.samples, streamed.samples, strict=True):
            assert (a.text, a.finish_reason) == (b.text, b.finish_reason)
            assert [t for t in a.tokens if t.text] == [t for t in b.tokens if t.text]
