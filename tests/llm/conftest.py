"""Fixtures for the language-model tests: offline environment, the embedded model, stub servers."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator

import pytest

from llm.llm_stub import Behaviour, StubServer
from llm.tiny_hf import HAVE_HF, TinyLM, build_tiny_lm
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model

_PROXY_VARS = ("http_proxy", "https_proxy", "all_proxy", "HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY")


@pytest.fixture(scope="session", autouse=True)
def offline_environment() -> Iterator[None]:
    """Run every LLM test as if there were no network: no hub access, no proxy."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HF_HUB_OFFLINE", "1")
        mp.setenv("NO_PROXY", "127.0.0.1,localhost")
        for name in _PROXY_VARS:
            mp.delenv(name, raising=False)
        for name in ("NSPLAN_LLM", "NSPLAN_CACHE", "OPENAI_BASE_URL", "OPENAI_API_KEY"):
            mp.delenv(name, raising=False)
        yield


@pytest.fixture(scope="session")
def embedded_model() -> Iterator[EmbeddedModel]:
    """The embedded SmolLM2 model, loaded once for the whole session.

    One thread: on a shared 2-core machine llama.cpp's two threads wait on each other and
    generate 10 to 30 times slower than one (measured: 3 s against 24-100 s for 48 tokens).
    """
    config = EmbeddedConfig(find_embedded_model(), n_ctx=2048, n_threads=1, backend="embedded")
    model = EmbeddedModel(config)
    model.http_address  # noqa: B018 - load now, so the first test does not pay for it
    yield model
    model.close()


@pytest.fixture
def stub() -> Iterator[Callable[..., StubServer]]:
    """Start stub OpenAI-compatible servers: ``stub(refuse_n=True)``; all stop after the test."""
    started: list[StubServer] = []

    def start(**behaviour: object) -> StubServer:
        server = StubServer(Behaviour(**behaviour))  # type: ignore[arg-type]
        server.__enter__()
        started.append(server)
        return server

    yield start
    for server in started:
        server.__exit__(None, None, None)


@pytest.fixture
def sleeps() -> list[float]:
    """A list that a fake ``sleep`` appends its delays to (retries without waiting)."""
    return []


@pytest.fixture
def tmp_cache(tmp_path: os.PathLike[str]) -> str:
    """A fresh cache file path, in a folder that exists (``--cache`` makes no folder)."""
    os.makedirs(os.path.join(str(tmp_path), "cache"), exist_ok=True)
    return os.path.join(str(tmp_path), "cache", "llm.sqlite3")


@pytest.fixture(scope="session")
def tiny_lm(tmp_path_factory: pytest.TempPathFactory) -> TinyLM:
    """A byte-level BPE tokenizer, a chat template and a tiny random Llama, in a folder."""
    if not HAVE_HF:
        pytest.skip("needs torch, transformers and tokenizers (pip install 'nsplan[hf]')")
    return build_tiny_lm(tmp_path_factory.mktemp("tiny-llama"), sentencepiece=False)


@pytest.fixture(scope="session")
def tiny_sp_lm(tmp_path_factory: pytest.TempPathFactory) -> TinyLM:
    """The same with a SentencePiece-style (Metaspace) tokenizer."""
    if not HAVE_HF:
        pytest.skip("needs torch, transformers and tokenizers (pip install 'nsplan[hf]')")
    return build_tiny_lm(tmp_path_factory.mktemp("tiny-sp-llama"), sentencepiece=True)
