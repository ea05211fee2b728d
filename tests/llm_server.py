"""A real llama.cpp HTTP server on 127.0.0.1 with the embedded GGUF, as a pytest fixture.

Minimal stand-in written by the mcts helper until the llm helper's fixture of the same name
lands (the lead keeps one): the embedded backend's in-process llama.cpp already listens on
loopback, with a bearer key; the ``openai:`` backend talks to it over real HTTP.
``spec`` asks for llama.cpp-style grammars when this checkout's openai backend knows the
``grammar`` option (``grammar_supported`` says whether it does).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from nsplan.errors import ConfigError, LLMConfigError
from nsplan.llm import make_model
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model

_KEY_ENV = "NSPLAN_TEST_LLAMA_KEY"


@dataclass(frozen=True)
class LlamaServer:
    """Where the server listens and the nsplan spec that reaches it."""

    base_url: str
    model: str
    spec: str
    grammar_supported: bool


@pytest.fixture(scope="session")
def llama_server() -> Iterator[LlamaServer]:
    """Start llama.cpp's server with SmolLM2 on 127.0.0.1 for the session."""
    engine = EmbeddedModel(EmbeddedConfig(find_embedded_model(), n_ctx=2048, n_threads=1))
    base_url = engine.http_address + "/v1"
    name = engine.identity.model
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(_KEY_ENV, engine.http_api_key)
        mp.setenv("NO_PROXY", "127.0.0.1,localhost")
        spec = f"openai:{name}?base_url={base_url}&api_key_env={_KEY_ENV}"
        try:
            make_model(spec + "&grammar=llama")
            spec, supported = spec + "&grammar=llama", True
        except (ConfigError, LLMConfigError):
            supported = False
        yield LlamaServer(base_url, name, spec, supported)
    engine.close()
