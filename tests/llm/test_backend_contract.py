"""One behaviour suite for every LanguageModel: the same contract, run on each backend.

The backends: ``embedded`` (SmolLM2 in-process), ``gguf:`` (the same file named by path),
``openai:`` (against the real llama.cpp server of the ``llama_server`` fixture),
``hf:`` (the tiny offline transformers model) and the cached wrapper around ``embedded``.
The contract: the same seed gives the same samples, and sample i does not depend on n;
temperature 0 is deterministic; a stop string ends a sample and is not part of it; n samples
come back indexed 0..n-1; token log-probabilities tile the text; a prompt longer than the
context raises ContextOverflowError; a grammar is honoured, or every sample records
``Fallback.NO_GRAMMAR``. Backend-specific behaviour stays in each backend's own tests.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from llm.tiny_hf import CONTEXT as HF_CONTEXT
from llm.tiny_hf import TinyLM
from llm_server import LlamaServer
from nsplan.errors import ContextOverflowError
from nsplan.llm import (
    CachedModel,
    ChatMessage,
    Fallback,
    FinishReason,
    LanguageModel,
    LLMCache,
    LLMRequest,
    Sample,
    make_model,
    span_logprob,
)
from nsplan.llm.embedded import EmbeddedModel, find_embedded_model


@dataclass(frozen=True)
class Backend:
    """A model under test, its context size in tokens, and whether it applies grammars."""

    name: str
    model: LanguageModel
    context: int
    honours_grammar: bool


_EMBEDDED = (pytest.mark.embedded,)
_SLOW = (pytest.mark.embedded, pytest.mark.slow)


@pytest.fixture(scope="module")
def gguf_model() -> Iterator[LanguageModel]:
    """The embedded GGUF file named by path through ``gguf:``: a second, separate load."""
    model = make_model(f"gguf:{find_embedded_model()}?n_ctx=512&threads=1")
    yield model
    model.close()


@pytest.fixture(
    params=[
        pytest.param("embedded", marks=_EMBEDDED),
        pytest.param("gguf", marks=_EMBEDDED),
        pytest.param("openai", marks=_SLOW),
        pytest.param("hf", marks=(pytest.mark.slow,)),
        pytest.param("cached", marks=_EMBEDDED),
    ]
)
def backend(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Backend]:
    """Each LanguageModel implementation, built the way a user would build it."""
    name = request.param
    if name == "embedded":
        embedded: EmbeddedModel = request.getfixturevalue("embedded_model")
        yield Backend(name, embedded, embedded.config.n_ctx, True)
    elif name == "gguf":
        yield Backend(name, request.getfixturevalue("gguf_model"), 512, True)
    elif name == "openai":
        server: LlamaServer = request.getfixturevalue("llama_server")
        model = make_model(server.spec, env={})
        yield Backend(name, model, server.n_ctx, True)
        model.close()
    elif name == "hf":
        tiny: TinyLM = request.getfixturevalue("tiny_lm")
        yield Backend(name, make_model(f"hf:{tiny.path}?device=cpu"), HF_CONTEXT, False)
    else:
        inner: EmbeddedModel = request.getfixturevalue("embedded_model")
        cache = LLMCache(tmp_path / "llm.sqlite3")
        yield Backend(name, CachedModel(inner, cache), inner.config.n_ctx, True)
        cache.close()


def _assert_tiled(sample: Sample) -> None:
    """Tokens tile the text exactly, with finite log-probabilities <= 0."""
    assert sample.has_logprobs and (sample.tokens or not sample.text)
    position = 0
    for token in sample.tokens:
        assert math.isfinite(token.logprob) and token.logprob <= 0.0
        assert token.offset == position
        assert sample.text[token.offset : token.end] == token.text
        position = token.end
    assert position == len(sample.text)


_PROMPT = "(pick-up a)\n(stack a b)\n("
_CHAT = (ChatMessage("user", "Stack block a on block b."),)


def test_the_same_seed_gives_the_same_samples(backend: Backend) -> None:
    """Seeded sampling repeats itself, and sample i is the same whether asked with n or alone."""
    request = LLMRequest(prompt=_PROMPT, n=3, max_tokens=6, temperature=1.0, seed=5)
    first = backend.model.complete(request)
    assert backend.model.complete(request).texts == first.texts
    assert backend.model.complete(request.with_samples(1, 1)).texts == first.texts[1:2]


def test_temperature_zero_is_deterministic(backend: Backend) -> None:
    """At temperature 0 every sample, whatever its seed, is the same greedy text."""
    request = LLMRequest(messages=_CHAT, n=2, max_tokens=8, temperature=0.0, seed=1)
    done = backend.model.complete(request)
    assert done.texts[0] == done.texts[1]
    assert backend.model.complete(replace(request, seed=2)).texts == done.texts


def test_n_samples_come_back_indexed_and_tiled(backend: Backend) -> None:
    """n samples, indexed 0..n-1, each tiled by its tokens; a span's weight sums its tokens."""
    for request in (
        LLMRequest(prompt=_PROMPT, n=3, max_tokens=6, temperature=1.0, seed=3),
        LLMRequest(messages=_CHAT, n=2, max_tokens=6, temperature=0.8, seed=3),
    ):
        done = backend.model.complete(request)
        assert [s.index for s in done.samples] == list(range(request.n))
        for sample in done.samples:
            _assert_tiled(sample)
            assert span_logprob(sample, 0, len(sample.text)) == pytest.approx(sample.logprob)


def test_a_stop_string_ends_the_sample(backend: Backend) -> None:
    """The text stops just before the first stop string, which is not part of it."""
    greedy = LLMRequest(prompt=_PROMPT, max_tokens=12, temperature=0.0)
    full = backend.model.complete(greedy).samples[0]
    # A stop string that starts a token and first occurs there: llama.cpp reports no
    # log-probability for a token a stop string cuts in two (the sample then says so).
    starts = [t for t in full.tokens[1:] if t.text.strip() and full.text.find(t.text) == t.offset]
    assert starts, f"the greedy sample has no token to stop at: {full.text!r}"
    stop = starts[0].text
    cut = full.text[: starts[0].offset]
    stopped = backend.model.complete(replace(greedy, stop=(stop,))).samples[0]
    assert stopped.text == cut and stopped.finish_reason is FinishReason.STOP
    _assert_tiled(stopped)


def test_a_prompt_longer_than_the_context_is_a_typed_error(backend: Backend) -> None:
    """A prompt of more tokens than the context raises ContextOverflowError."""
    request = LLMRequest(prompt="word " * (backend.context + 16), max_tokens=4, temperature=0.0)
    with pytest.raises(ContextOverflowError):
        backend.model.complete(request)


def test_a_grammar_is_honoured_or_its_absence_recorded(backend: Backend) -> None:
    """A backend either follows the GBNF grammar or marks every sample no_grammar."""
    request = LLMRequest(
        prompt="Is a on b? Answer:",
        n=2,
        max_tokens=8,
        temperature=1.0,
        grammar='root ::= " yes" | " no"',
    )
    done = backend.model.complete(request)
    if backend.honours_grammar:
        assert Fallback.NO_GRAMMAR not in done.fallbacks
        assert set(done.texts) <= {" yes", " no"}, done.texts
    else:
        assert all(Fallback.NO_GRAMMAR in s.fallbacks for s in done.samples)
        assert Fallback.NO_GRAMMAR in done.fallbacks
