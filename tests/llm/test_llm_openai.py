"""The OpenAI-compatible backend against a real HTTP server on 127.0.0.1 (stub or llama.cpp)."""

from __future__ import annotations

import random
import time
from collections.abc import Callable

import pytest

from llm.llm_stub import StubServer, free_port
from nsplan.errors import (
    ContextOverflowError,
    LLMConfigError,
    LLMConnectionError,
    LLMResponseError,
)
from nsplan.llm import (
    CachedModel,
    ChatMessage,
    Fallback,
    LLMCache,
    LLMRequest,
    line_logprobs,
    make_model,
)
from nsplan.llm.openai_compat import OpenAICompatModel, OpenAIConfig

StubFactory = Callable[..., StubServer]
CHAT = LLMRequest(messages=(ChatMessage("user", "Plan the blocks."),), n=3, temperature=0.8)
RAW = LLMRequest(prompt="(define (problem p)", n=2, temperature=0.8)


def _model(
    url: str, sleeps: list[float] | None = None, *, model: str = "stub-model", **kw: object
) -> OpenAICompatModel:
    record = sleeps if sleeps is not None else []
    settings: dict[str, object] = {"timeout_s": 5.0, "backoff_s": 0.5} | kw
    config = OpenAIConfig(model=model, base_url=url, **settings)  # type: ignore[arg-type]
    return OpenAICompatModel(config, sleep=record.append, rng=random.Random(1))


def _tiles(text: str, tokens: tuple) -> bool:  # type: ignore[type-arg]
    pos = 0
    for t in tokens:
        if t.offset != pos or text[t.offset : t.end] != t.text:
            return False
        pos = t.end
    return pos == len(text)


def test_chat_with_native_n_and_logprobs(stub: StubFactory) -> None:
    """n samples come back in one request, each with tiled, finite, non-positive logprobs."""
    server = stub()
    model = _model(server.url)
    done = model.complete(CHAT)
    assert len(done.samples) == 3 and done.fallbacks == ()
    assert [s.index for s in done.samples] == [0, 1, 2]
    for sample in done.samples:
        assert sample.tokens and _tiles(sample.text, sample.tokens)
        assert all(t.logprob <= 0 for t in sample.tokens)
        assert line_logprobs(sample)
    bodies = server.seen.generation_bodies()
    assert len(bodies) == 1
    assert bodies[0]["n"] == 3 and bodies[0]["logprobs"] is True and bodies[0]["top_logprobs"] == 1
    assert done.usage.prompt_tokens == 7
    model.close()


def test_raw_completion_reads_legacy_logprob_arrays(stub: StubFactory) -> None:
    """The completions endpoint's tokens/token_logprobs arrays become tiled tokens."""
    server = stub()
    done = _model(server.url).complete(RAW)
    assert len(done.samples) == 2 and done.fallbacks == ()
    assert all(_tiles(s.text, s.tokens) and s.tokens for s in done.samples)
    body = server.seen.generation_bodies()[0]
    assert body["prompt"] == RAW.prompt and body["logprobs"] == 1


def test_server_refusing_n_falls_back_to_separate_requests(stub: StubFactory) -> None:
    """A 400 naming 'n' makes the backend send one request per sample, and say so."""
    server = stub(refuse_n=True)
    model = _model(server.url)
    done = model.complete(CHAT)
    assert len(done.samples) == 3
    assert Fallback.N_SEPARATE_REQUESTS in done.fallbacks
    assert all(Fallback.N_SEPARATE_REQUESTS in s.fallbacks for s in done.samples)
    bodies = server.seen.generation_bodies()
    assert [b.get("n") for b in bodies] == [3, None, None, None]
    assert len({b.get("seed") for b in bodies[1:]}) == 3  # each sample its own seed
    # The refusal is remembered: the next call goes straight to separate requests.
    model.complete(CHAT)
    assert len(server.seen.generation_bodies()) == 7


def test_refusal_worded_like_llama_cpp_is_detected(stub: StubFactory) -> None:
    """llama.cpp's "Field 'n': Value must be between 1 <= value <= 1" counts as refusing n."""
    message = "Field 'n': Value must be between 1 <= value <= 1, but got 3"
    server = stub(refuse_n=True, refuse_n_message=message, refuse_n_param=None)
    done = _model(server.url).complete(CHAT)
    assert Fallback.N_SEPARATE_REQUESTS in done.fallbacks


def test_server_ignoring_n_is_detected_from_the_reply(stub: StubFactory) -> None:
    """A server that silently returns one choice for n=3 gets the other two asked separately."""
    server = stub(ignore_n=True)
    done = _model(server.url).complete(CHAT)
    assert len(done.samples) == 3 and len(set(done.texts)) >= 2
    assert Fallback.N_SEPARATE_REQUESTS in done.fallbacks
    assert len(server.seen.generation_bodies()) == 3


def test_reply_without_logprobs_is_recorded(stub: StubFactory) -> None:
    """Samples without logprobs have no tokens and carry the no_logprobs fallback."""
    server = stub(omit_logprobs=True)
    done = _model(server.url).complete(CHAT)
    assert Fallback.NO_LOGPROBS in done.fallbacks
    assert all(not s.tokens and not s.has_logprobs for s in done.samples)


def test_server_refusing_logprobs_falls_back(stub: StubFactory) -> None:
    """A 400 about logprobs makes the backend ask again without them, and say so."""
    server = stub(refuse_logprobs=True)
    model = _model(server.url)
    done = model.complete(CHAT)
    assert len(done.samples) == 3 and Fallback.NO_LOGPROBS in done.fallbacks
    bodies = server.seen.generation_bodies()
    assert bodies[0].get("logprobs") is True and "logprobs" not in bodies[-1]


def test_rate_limits_are_retried_with_backoff(stub: StubFactory, sleeps: list[float]) -> None:
    """429s are retried with growing, jittered delays, then the call succeeds."""
    server = stub(fail_first=3, fail_status=429)
    done = _model(server.url, sleeps, max_retries=4).complete(CHAT)
    assert len(done.samples) == 3
    assert len(sleeps) == 3
    assert 0.25 <= sleeps[0] <= 0.75 and 1.0 <= sleeps[2] <= 3.0
    assert len(server.seen.generation_bodies()) == 4


def test_retry_after_header_is_honoured(stub: StubFactory, sleeps: list[float]) -> None:
    """A Retry-After header sets the delay."""
    server = stub(fail_first=1, fail_status=503, retry_after="2")
    _model(server.url, sleeps).complete(CHAT)
    assert sleeps == [2.0]


def test_persistent_5xx_ends_in_a_connection_error(stub: StubFactory, sleeps: list[float]) -> None:
    """A server that keeps failing raises LLMConnectionError after the retries."""
    server = stub(fail_first=100, fail_status=500)
    with pytest.raises(LLMConnectionError, match="HTTP 500"):
        _model(server.url, sleeps, max_retries=2).complete(CHAT)
    assert len(sleeps) == 2 and len(server.seen.generation_bodies()) == 3


def test_malformed_json_is_a_response_error(stub: StubFactory) -> None:
    """A 200 whose body is not JSON raises LLMResponseError."""
    server = stub(malformed=True)
    with pytest.raises(LLMResponseError, match="not JSON"):
        _model(server.url).complete(CHAT)


def test_reply_without_choices_is_a_response_error(stub: StubFactory) -> None:
    """A JSON reply without choices raises LLMResponseError."""
    server = stub(no_choices=True)
    with pytest.raises(LLMResponseError, match="choices"):
        _model(server.url).complete(CHAT)


def test_wrong_key_is_a_config_error(stub: StubFactory) -> None:
    """HTTP 401 names the API key as the thing to fix."""
    server = stub(status=401)
    with pytest.raises(LLMConfigError, match="OPENAI_API_KEY"):
        _model(server.url).complete(CHAT)


def test_unknown_model_is_a_config_error(stub: StubFactory) -> None:
    """HTTP 404 for the model names the model as the thing to fix."""
    server = stub()
    with pytest.raises(LLMConfigError, match="does not know model 'gpt-9'"):
        _model(server.url, model="gpt-9").complete(CHAT)


def test_context_overflow_is_typed(stub: StubFactory) -> None:
    """A 'maximum context length' 400 raises ContextOverflowError."""
    server = stub(overflow=True)
    with pytest.raises(ContextOverflowError):
        _model(server.url).complete(CHAT)


def test_unreachable_server_is_a_connection_error(sleeps: list[float]) -> None:
    """Nothing listening: retried, then LLMConnectionError naming the URL."""
    url = f"http://127.0.0.1:{free_port()}/v1"
    with pytest.raises(LLMConnectionError, match="cannot reach") as info:
        _model(url, sleeps, max_retries=2).complete(CHAT)
    assert url in str(info.value)
    assert len(sleeps) == 2


def test_timeout_is_a_connection_error(stub: StubFactory, sleeps: list[float]) -> None:
    """A server slower than the timeout raises LLMConnectionError after the retries."""
    server = stub(delay_s=1.5)
    start = time.monotonic()
    with pytest.raises(LLMConnectionError, match="did not answer"):
        _model(server.url, sleeps, timeout_s=0.2, max_retries=1).complete(CHAT)
    assert time.monotonic() - start < 1.4


def test_info_probes_n_and_logprobs_only_when_asked(stub: StubFactory) -> None:
    """With probe on, info() tests n and logprobs; context size comes from /models."""
    good = _model(stub(context_length=4096).url, probe=True).info()
    assert (good.context_size, good.supports_n, good.supports_logprobs) == (4096, True, True)
    poor = _model(stub(refuse_n=True, omit_logprobs=True, list_models=False).url, probe=True)
    described = poor.info()
    assert (described.context_size, described.supports_n, described.supports_logprobs) == (
        None,
        False,
        False,
    )


def test_info_sends_no_billable_request_by_default(stub: StubFactory) -> None:
    """info() without ?probe=1 reads /models only: n and logprobs are reported as unknown."""
    server = stub(context_length=4096)
    info = make_model(f"openai:stub-model?base_url={server.url}", env={}).info()
    assert server.seen.generation_bodies() == []
    assert (info.context_size, info.supports_n, info.supports_logprobs) == (4096, None, None)
    assert "probe=1" in dict(info.details)["probe"]
    probed = make_model(f"openai:stub-model?base_url={server.url}&probe=1", env={}).info()
    assert len(server.seen.generation_bodies()) == 1
    assert probed.supports_n is True and probed.supports_logprobs is True


class _SilentServer:
    """A real TCP server on 127.0.0.1 that accepts connections and never answers."""

    def __init__(self) -> None:
        import socket
        import threading

        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.accepted: list[socket.socket] = []
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.accepted.append(conn)  # held open, never read from or written to

    def close(self) -> None:
        self.sock.close()
        for conn in self.accepted:
            conn.close()


def test_a_server_that_accepts_and_never_answers_fails_within_the_budget() -> None:
    """Each attempt waits `timeout`, retries follow, and `total_timeout` caps the whole wait."""
    silent = _SilentServer()
    try:
        base = f"openai:m?base_url=http://127.0.0.1:{silent.port}/v1&connect_timeout=0.3"
        start = time.monotonic()
        with pytest.raises(LLMConnectionError, match="did not answer within 0.3 s"):
            make_model(f"{base}&timeout=0.3&retries=1", env={}).complete(CHAT)
        assert 0.6 <= time.monotonic() - start < 3.0
        assert len(silent.accepted) == 2  # one attempt and one retry, each connected
        start = time.monotonic()
        with pytest.raises(LLMConnectionError, match="did not answer"):
            make_model(f"{base}&timeout=0.5&retries=20&total_timeout=1.2", env={}).complete(CHAT)
        assert time.monotonic() - start < 2.5  # the total, not 21 attempts of 0.5 s
    finally:
        silent.close()


def test_default_waits_are_ones_a_user_would_sit_through() -> None:
    """The defaults: 10 s to connect, 60 s per reply, 2 retries, 150 s for a request in all."""
    model = make_model("openai:m?base_url=http://127.0.0.1:9/v1", env={})
    assert isinstance(model, OpenAICompatModel)
    config = model.config
    assert (config.connect_timeout_s, config.timeout_s, config.max_retries) == (10.0, 60.0, 2)
    assert config.total_timeout_s == 150.0
    assert config.probe is False


def test_missing_key_for_openai_itself_is_a_config_error() -> None:
    """Without a base URL (OpenAI itself) and without OPENAI_API_KEY the first call says so."""
    model = make_model("openai:gpt-4o-mini", env={})
    with pytest.raises(LLMConfigError, match="OPENAI_API_KEY"):
        model.complete(CHAT)


def test_base_url_comes_from_flag_option_or_environment(stub: StubFactory) -> None:
    """--llm-base-url beats ?base_url= beats OPENAI_BASE_URL."""
    env = {"OPENAI_BASE_URL": "http://127.0.0.1:1/v1"}
    assert make_model("openai:m", env=env).identity.fingerprint == (
        ("base_url", "http://127.0.0.1:1/v1"),
    )
    spec = "openai:m?base_url=http://127.0.0.1:2/v1"
    assert "127.0.0.1:2" in make_model(spec, env=env).identity.fingerprint[0][1]
    flag = make_model(spec, base_url="http://127.0.0.1:3/v1", env=env)
    assert "127.0.0.1:3" in flag.identity.fingerprint[0][1]


def test_cached_openai_calls_replay_with_their_fallbacks(stub: StubFactory, tmp_cache: str) -> None:
    """Cached samples keep their fallbacks; a failed call caches nothing."""
    server = stub(refuse_n=True, omit_logprobs=True)
    model = CachedModel(_model(server.url), LLMCache(tmp_cache))
    first = model.complete(CHAT)
    again = model.complete(CHAT)
    assert again.cached_samples == 3 and again.fallbacks == first.fallbacks
    assert set(again.fallbacks) == {Fallback.N_SEPARATE_REQUESTS, Fallback.NO_LOGPROBS}
    broken = CachedModel(_model(stub(status=500).url, max_retries=0), LLMCache(tmp_cache))
    with pytest.raises(LLMConnectionError):
        broken.complete(LLMRequest(prompt="other"))
    assert LLMCache(tmp_cache).stats().samples == 3


_GBNF = 'root ::= "(pick-up a)" | "(stack a b)"'


@pytest.mark.parametrize(
    ("option", "field"), [("&grammar=llama", "grammar"), ("&grammar=vllm", "guided_grammar")]
)
def test_grammar_is_sent_in_the_field_the_spec_names(
    stub: StubFactory, option: str, field: str
) -> None:
    """grammar=llama sends llama.cpp's `grammar` field, grammar=vllm vLLM's `guided_grammar`."""
    server = stub()
    model = make_model(f"openai:stub-model?base_url={server.url}{option}", env={})
    done = model.complete(LLMRequest(prompt="(", n=2, grammar=_GBNF))
    assert Fallback.NO_GRAMMAR not in done.fallbacks
    body = server.seen.generation_bodies()[0]
    assert body[field] == _GBNF
    (other,) = {"grammar", "guided_grammar"} - {field}
    assert other not in body
    model.complete(LLMRequest(prompt="(", n=1))  # no grammar asked: none sent
    assert field not in server.seen.generation_bodies()[-1]


def test_grammar_is_dropped_and_recorded_by_default(stub: StubFactory, tmp_cache: str) -> None:
    """Without a grammar option the grammar is not sent and every sample says no_grammar."""
    server = stub()
    plain = make_model(f"openai:stub-model?base_url={server.url}", env={})
    done = CachedModel(plain, LLMCache(tmp_cache)).complete(
        LLMRequest(prompt="(", n=2, grammar=_GBNF)
    )
    assert Fallback.NO_GRAMMAR in done.fallbacks
    assert all(Fallback.NO_GRAMMAR in s.fallbacks for s in done.samples)
    body = server.seen.generation_bodies()[0]
    assert "grammar" not in body and "guided_grammar" not in body
    again = CachedModel(plain, LLMCache(tmp_cache)).complete(
        LLMRequest(prompt="(", n=2, grammar=_GBNF)
    )
    assert again.cached_samples == 2 and Fallback.NO_GRAMMAR in again.fallbacks
    llama = make_model(f"openai:stub-model?base_url={server.url}&grammar=llama", env={})
    assert llama.identity != plain.identity  # constrained samples are cached apart
    with pytest.raises(LLMConfigError, match="grammar must be one of"):
        make_model(f"openai:stub-model?base_url={server.url}&grammar=sglang", env={})
