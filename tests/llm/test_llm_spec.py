"""Parsing --llm specs and choosing backends from the registry."""

from __future__ import annotations

import pytest

from nsplan.errors import LLMConfigError
from nsplan.llm import BACKENDS, LLMSpec, default_spec, make_model, parse_spec


def test_registry_lists_every_backend() -> None:
    """The registry is an explicit dict of the four backends."""
    assert set(BACKENDS) == {"embedded", "gguf", "openai", "hf"}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("embedded", LLMSpec("embedded")),
        ("embedded?n_ctx=8192", LLMSpec("embedded", None, (("n_ctx", "8192"),))),
        ("gguf:/m/x.gguf", LLMSpec("gguf", "/m/x.gguf")),
        ("gguf:C:\\models\\x.gguf", LLMSpec("gguf", "C:\\models\\x.gguf")),
        ("openai:gpt-4o-mini", LLMSpec("openai", "gpt-4o-mini")),
        ("openai:org/model:tag", LLMSpec("openai", "org/model:tag")),
        (
            "openai:m?base_url=http://127.0.0.1:8000/v1&timeout=5",
            LLMSpec("openai", "m", (("base_url", "http://127.0.0.1:8000/v1"), ("timeout", "5"))),
        ),
        ("hf:/models/smol?device=cpu", LLMSpec("hf", "/models/smol", (("device", "cpu"),))),
        ("  OpenAI:m ", LLMSpec("openai", "m")),
    ],
)
def test_specs_parse(text: str, expected: LLMSpec) -> None:
    """Backend, target and options are read; str() writes the spec back."""
    spec = parse_spec(text)
    assert spec == expected
    assert parse_spec(str(spec)) == spec


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("llama", "unknown --llm backend"),
        ("/models/x.gguf", "gguf:PATH"),
        ("gguf", "needs a target"),
        ("openai", "needs a target"),
        ("embedded:foo", "takes no target"),
        ("embedded?colour=red", "unknown option"),
        ("embedded?n_ctx", "KEY=VALUE"),
        ("openai:m?timeout=soon", "number"),
    ],
)
def test_bad_specs_say_what_to_fix(text: str, message: str) -> None:
    """A bad spec is an LLMConfigError whose message points at the problem."""
    with pytest.raises(LLMConfigError, match=message):
        make_model(parse_spec(text), env={})


def test_default_comes_from_the_environment() -> None:
    """NSPLAN_LLM sets the default spec; without it the default is embedded."""
    assert default_spec({}) == "embedded"
    assert default_spec({"NSPLAN_LLM": "openai:m"}) == "openai:m"
    model = make_model(None, env={"NSPLAN_LLM": "openai:m", "OPENAI_BASE_URL": "http://h/v1"})
    assert model.identity.backend == "openai" and model.identity.model == "m"


def test_api_key_env_option_picks_the_variable() -> None:
    """?api_key_env=NAME reads the key from another variable (several providers at once)."""
    model = make_model("openai:m?api_key_env=OTHER_KEY", env={"OTHER_KEY": "sk-x"})
    assert model.config.api_key == "sk-x"  # type: ignore[attr-defined]
