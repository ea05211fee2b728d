"""Requests, samples and seeds: validation, hashing and round trips."""

from __future__ import annotations

import importlib

import pytest

from nsplan.errors import ConfigError, LLMResponseError
from nsplan.llm import (
    ChatMessage,
    Fallback,
    FinishReason,
    Image,
    LLMRequest,
    Sample,
    Token,
    Usage,
    sample_seed,
)


def test_request_needs_exactly_one_of_messages_or_prompt() -> None:
    """A request is either chat or raw, never both or neither."""
    with pytest.raises(ConfigError):
        LLMRequest()
    with pytest.raises(ConfigError):
        LLMRequest(prompt="x", messages=(ChatMessage("user", "y"),))
    assert LLMRequest(prompt="x").is_chat is False
    assert LLMRequest(messages=(ChatMessage("user", "y"),)).is_chat is True


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n": 0},
        {"temperature": -0.1},
        {"temperature": float("nan")},
        {"top_p": 0.0},
        {"top_p": 1.5},
        {"max_tokens": 0},
        {"stop": ("",)},
        {"first_sample": -1},
    ],
)
def test_bad_sampling_values_are_config_errors(kwargs: dict[str, object]) -> None:
    """Out-of-range sampling options raise ConfigError, naming the option."""
    with pytest.raises(ConfigError):
        LLMRequest(prompt="x", **kwargs)  # type: ignore[arg-type]


def test_unknown_role_and_lists_are_rejected() -> None:
    """Roles are checked, and lists (unhashable) are refused in favour of tuples."""
    with pytest.raises(ConfigError):
        ChatMessage("robot", "hi")
    with pytest.raises(ConfigError):
        LLMRequest(messages=[ChatMessage("user", "hi")])  # type: ignore[arg-type]


def test_requests_are_hashable_values() -> None:
    """Equal requests are equal and hash alike (they are frozen values)."""
    a = LLMRequest(messages=(ChatMessage("user", "hi", (Image(b"\x89PNG"),)),), stop=("\n",))
    b = LLMRequest(messages=(ChatMessage("user", "hi", (Image(b"\x89PNG"),)),), stop=("\n",))
    assert a == b and hash(a) == hash(b)


def test_cache_form_ignores_n_and_first_sample_but_not_sampling() -> None:
    """n and first_sample do not change a request's identity; temperature does."""
    base = LLMRequest(prompt="x", temperature=0.5)
    assert base.cache_form() == LLMRequest(prompt="x", temperature=0.5, n=7).cache_form()
    assert base.cache_form() == base.with_samples(3, 2).cache_form()
    assert base.cache_form() != LLMRequest(prompt="x", temperature=0.6).cache_form()


def test_images_are_named_by_digest_in_the_cache_form() -> None:
    """The cache form holds an image digest, not the image bytes."""
    msg = ChatMessage("user", "what is this", (Image(b"abc" * 1000, "image/png"),))
    form = LLMRequest(messages=(msg,)).cache_form()
    assert form["messages"][0]["images"][0].startswith("image/png:")
    assert len(str(form)) < 500
    wire = msg.to_openai()
    assert wire["content"][1]["image_url"]["url"].startswith("data:image/png;base64,")


def test_unreadable_image_file_is_a_config_error() -> None:
    """An image path that cannot be read raises ConfigError naming it."""
    with pytest.raises(ConfigError):
        Image.from_path("/nonexistent/cat.png")


def test_sample_seeds_are_stable_distinct_and_small() -> None:
    """Per-sample seeds depend on (seed, index) only, differ, and fit a signed int32."""
    seeds = {sample_seed(0, i) for i in range(100)}
    assert len(seeds) == 100
    assert sample_seed(0, 1) != sample_seed(1, 0)
    assert sample_seed(5, 3) == sample_seed(5, 3)
    assert all(0 <= s < 2**31 for s in seeds if s is not None)
    assert sample_seed(None, 3) is None


def test_sample_round_trips_through_dict() -> None:
    """Sample.to_record / from_record is lossless (floats included)."""
    sample = Sample(
        2,
        "ab",
        (Token("a", -0.1234567890123, 0), Token("b", -2.5, 1)),
        FinishReason.LENGTH,
        Usage(3, 2, 0.25),
        (Fallback.APPROXIMATE_OFFSETS,),
    )
    again = Sample.from_record(sample.to_record())
    assert again == sample
    assert Sample.from_record(sample.to_record(), cached=True).cached


def test_malformed_stored_sample_is_a_response_error() -> None:
    """A dict that is not a stored sample raises a typed error, not KeyError."""
    with pytest.raises(LLMResponseError):
        Sample.from_record({"index": 0, "text": "x"})


def test_finish_reasons_map_onto_ours() -> None:
    """Server finish reasons map onto stop/length/content_filter/other."""
    assert FinishReason.parse("stop") is FinishReason.STOP
    assert FinishReason.parse("eos") is FinishReason.STOP
    assert FinishReason.parse("length") is FinishReason.LENGTH
    assert FinishReason.parse("tool_calls") is FinishReason.OTHER
    assert FinishReason.parse(None) is FinishReason.OTHER


def test_public_api_names_exist() -> None:
    """Everything in nsplan.llm.__all__ is importable and public."""
    module = importlib.import_module("nsplan.llm")
    assert len(module.__all__) == len(set(module.__all__))
    for name in module.__all__:
        assert hasattr(module, name), name
        assert not name.startswith("_")


def test_importing_the_package_does_not_import_heavy_backends() -> None:
    """nsplan.llm loads neither the openai SDK nor torch until a backend needs them."""
    import subprocess
    import sys

    code = (
        "import sys, nsplan.llm, nsplan.cli.llm_cmd\n"
        "print(','.join(m for m in ('openai', 'torch', 'transformers', 'xllamacpp') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
