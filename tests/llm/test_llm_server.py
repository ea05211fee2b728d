"""The openai: backend against a real llama.cpp HTTP server (the shared llama_server fixture).

What the MCTS planner needs from a server: n samples in as few calls as the server allows,
token log-probabilities that tile each sample, a GBNF grammar honoured, and weights that are
the model's own: for the same GGUF at temperature 0 the server's log-probabilities must equal
the in-process embedded backend's within ``LOGPROB_TOLERANCE`` per token.
"""

from __future__ import annotations

import json
import math
import os
import urllib.request

import pytest

from llm_server import LlamaServer, start_llama_server, stop_llama_server
from nsplan.llm import (
    CachedModel,
    ChatMessage,
    Fallback,
    FinishReason,
    LLMCache,
    LLMRequest,
    Sample,
    line_logprobs,
    make_model,
)
from nsplan.llm.embedded import EmbeddedModel, find_embedded_model

pytestmark = [pytest.mark.embedded, pytest.mark.slow]

#: Same weights, same llama.cpp build: measured differences are 0.0; the tolerance allows for
#: a different batch split of the prompt, which reorders floating-point sums.
LOGPROB_TOLERANCE = 1e-3

_PLAN = 'root ::= action ("\\n" action)?\naction ::= "(pick-up a)" | "(stack a b)" | "(put-down a)"'


def _tiles(sample: Sample) -> bool:
    pos = 0
    for token in sample.tokens:
        if token.offset != pos or not (math.isfinite(token.logprob) and token.logprob <= 0):
            return False
        pos = token.end
    return pos == len(sample.text) and bool(sample.tokens)


def test_the_fixture_is_a_listening_openai_server(llama_server: LlamaServer) -> None:
    """/v1/models lists the alias the spec asks for; the spec sends grammars the llama.cpp way."""
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open(llama_server.base_url + "/models", timeout=10) as resp:
        listed = [m["id"] for m in json.loads(resp.read())["data"]]
    assert listed == [llama_server.model]
    assert llama_server.spec.startswith(f"openai:{llama_server.model}?base_url=http://127.0.0.1:")
    assert "grammar=llama" in llama_server.spec
    info = make_model(llama_server.spec, env={}).info()
    assert info.context_size == llama_server.n_ctx


def test_n_samples_with_token_logprobs(llama_server: LlamaServer) -> None:
    """n seeded samples, one request each (one slot), each tiled by log-probability tokens."""
    model = make_model(llama_server.spec, env={})
    request = LLMRequest(
        messages=(ChatMessage("user", "Name a colour."),), n=3, max_tokens=6, temperature=1.0
    )
    done = model.complete(request)
    assert [s.index for s in done.samples] == [0, 1, 2]
    assert set(done.fallbacks) == {Fallback.N_SEPARATE_REQUESTS}
    assert all(_tiles(s) for s in done.samples)
    assert len(set(done.texts)) > 1
    # Seeded per sample index: asking for sample 2 alone gives the same sample 2.
    assert model.complete(request.with_samples(2, 1)).texts == done.texts[2:]


def test_grammar_is_honoured_and_weights_each_line(llama_server: LlamaServer) -> None:
    """With grammar=llama every sample follows the GBNF; without it, no_grammar is recorded."""
    prompt = LLMRequest(
        prompt="A plan for the blocks:\n", n=3, max_tokens=48, temperature=1.0, grammar=_PLAN
    )
    done = make_model(llama_server.spec, env={}).complete(prompt)
    allowed = {"(pick-up a)", "(stack a b)", "(put-down a)"}
    assert Fallback.NO_GRAMMAR not in done.fallbacks
    for sample in done.samples:
        assert sample.finish_reason is FinishReason.STOP, sample  # the grammar ended it
        lines = line_logprobs(sample)
        assert 1 <= len(lines) <= 2 and {line.text for line in lines} <= allowed, sample.text
        assert all(line.logprob < 0 for line in lines)
    plain_spec = llama_server.spec.replace("&grammar=llama", "")
    dropped = make_model(plain_spec, env={}).complete(prompt.with_samples(0, 1))
    assert Fallback.NO_GRAMMAR in dropped.fallbacks


@pytest.mark.parametrize(
    "request_",
    [
        LLMRequest(prompt="The capital of France is", max_tokens=12, temperature=0.0),
        LLMRequest(
            messages=(ChatMessage("user", "Stack block a on block b. One action per line."),),
            max_tokens=16,
            temperature=0.0,
        ),
    ],
    ids=["prompt", "chat"],
)
def test_logprobs_agree_with_the_embedded_backend(
    llama_server: LlamaServer, embedded_model: EmbeddedModel, request_: LLMRequest
) -> None:
    """Same GGUF, temperature 0: same text, same tokens, log-probabilities within tolerance."""
    served = make_model(llama_server.spec, env={}).complete(request_).samples[0]
    local = embedded_model.complete(request_).samples[0]
    assert served.text == local.text and served.text
    assert [t.text for t in served.tokens] == [t.text for t in local.tokens]
    worst = max(abs(a.logprob - b.logprob) for a, b in zip(served.tokens, local.tokens))
    assert worst <= LOGPROB_TOLERANCE, worst
    assert served.logprob == pytest.approx(local.logprob, abs=LOGPROB_TOLERANCE)


def test_the_server_answers_through_the_cache(llama_server: LlamaServer, tmp_cache: str) -> None:
    """A cached openai: model against the server replays its samples, fallbacks included."""
    model = CachedModel(make_model(llama_server.spec, env={}), LLMCache(tmp_cache))
    request = LLMRequest(prompt="1, 2, 3,", n=2, max_tokens=4, temperature=0.5, grammar=_PLAN)
    first = model.complete(request)
    again = model.complete(request)
    assert again.cached_samples == 2 and again.texts == first.texts
    assert again.fallbacks == first.fallbacks


def test_stopping_the_server_leaves_no_process() -> None:
    """start_llama_server / stop_llama_server: the child is gone afterwards, and its port closed."""
    proc, server = start_llama_server(find_embedded_model(), n_ctx=256, threads=1)
    assert make_model(server.spec, env={}).complete(LLMRequest(prompt="Hi", max_tokens=1)).samples
    stop_llama_server(proc)
    assert proc.returncode is not None
    with pytest.raises(ProcessLookupError):
        os.kill(server.pid, 0)
