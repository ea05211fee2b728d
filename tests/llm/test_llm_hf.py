"""The transformers backend: its decoding loop on NumPy (always), a real model (with the extra)."""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from nsplan.errors import ConfigError, LLMConfigError
from nsplan.llm import FinishReason, LLMRequest, make_model
from nsplan.llm.hf import HFConfig, HFModel, decode

VOCAB = ["<eos>", "(", "pick", "-up", " a", ")", "\n", "é"]


class FakeLM:
    """A tiny 'model': logits favour a fixed script of tokens, then end-of-sequence."""

    def __init__(self, script: Sequence[int]) -> None:
        self.script = list(script)
        self.fed: list[list[int]] = []

    def step(self, ids: Sequence[int]) -> np.ndarray:
        self.fed.append(list(ids))
        position = sum(len(f) for f in self.fed) - len(self.fed[0])
        target = self.script[position] if position < len(self.script) else 0
        logits = np.full(len(VOCAB), -2.0)
        logits[target] = 3.0
        return logits


def _detok(ids: Sequence[int]) -> str:
    return "".join(VOCAB[i] for i in ids)


def _decode(lm: FakeLM, **kw: object) -> object:
    args: dict[str, object] = {
        "max_tokens": 20,
        "temperature": 0.0,
        "top_p": 1.0,
        "rng": np.random.default_rng(0),
        "eos_ids": frozenset({0}),
    } | kw
    return decode(lm.step, [1, 2], _detok, **args)  # type: ignore[arg-type]


def test_greedy_decoding_follows_the_logits_and_stops_at_eos() -> None:
    """Temperature 0 picks the argmax each step; EOS ends the sample and is not in it."""
    lm = FakeLM([1, 2, 3, 4, 5, 6])
    out = _decode(lm)
    assert out.text == "(pick-up a)\n"  # type: ignore[attr-defined]
    assert out.finish_reason is FinishReason.STOP  # type: ignore[attr-defined]
    assert [t.text for t in out.tokens] == ["(", "pick", "-up", " a", ")", "\n"]  # type: ignore[attr-defined]
    expected = 3.0 - math.log(math.exp(3.0) + 7 * math.exp(-2.0))
    assert all(t.logprob == pytest.approx(expected) for t in out.tokens)  # type: ignore[attr-defined]
    assert lm.fed[0] == [1, 2] and all(len(f) == 1 for f in lm.fed[1:])


def test_max_tokens_and_stop_strings() -> None:
    """The token limit gives finish 'length'; a stop string cuts the text and its tokens."""
    out = _decode(FakeLM([1, 2, 3, 4, 5, 6]), max_tokens=3)
    assert out.text == "(pick-up" and out.finish_reason is FinishReason.LENGTH  # type: ignore[attr-defined]
    out = _decode(FakeLM([1, 2, 3, 4, 5, 6]), stop=["-u"])
    assert out.text == "(pick" and out.finish_reason is FinishReason.STOP  # type: ignore[attr-defined]
    assert "".join(t.text for t in out.tokens) == "(pick"  # type: ignore[attr-defined]


def test_sampling_is_seeded() -> None:
    """At temperature > 0 the same generator seed gives the same sample."""
    a = _decode(FakeLM([1, 2, 3]), temperature=5.0, rng=np.random.default_rng(3), max_tokens=6)
    b = _decode(FakeLM([1, 2, 3]), temperature=5.0, rng=np.random.default_rng(3), max_tokens=6)
    assert a.text == b.text  # type: ignore[attr-defined]


def test_top_p_keeps_only_the_nucleus() -> None:
    """With a tiny top_p only the most likely token can be drawn, even when hot."""
    out = _decode(
        FakeLM([1, 2, 3, 4, 5, 6]), temperature=2.0, top_p=0.01, rng=np.random.default_rng(1)
    )
    assert out.text == "(pick-up a)\n"  # type: ignore[attr-defined]


def test_folder_errors_need_no_torch(tmp_path: Path) -> None:
    """A missing folder, a folder without config.json, or without weights: LLMConfigError."""
    with pytest.raises(LLMConfigError, match="not found"):
        make_model(f"hf:{tmp_path / 'absent'}")
    with pytest.raises(LLMConfigError, match="config.json"):
        make_model(f"hf:{tmp_path}")
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(LLMConfigError, match="weight"):
        make_model(f"hf:{tmp_path}")
    with pytest.raises(ConfigError):
        HFConfig(tmp_path, device="tpu")


_HAVE_TORCH = all(importlib.util.find_spec(m) for m in ("torch", "transformers"))


@pytest.mark.skipif(_HAVE_TORCH, reason="only meaningful when the hf extra is absent")
def test_without_the_extra_the_error_says_how_to_install(tmp_path: Path) -> None:
    """With torch/transformers absent, the first call names `pip install 'nsplan[hf]'`."""
    (tmp_path / "config.json").write_text("{}")
    (tmp_path / "model.safetensors").write_bytes(b"\0" * 8)
    model = HFModel(HFConfig(tmp_path))
    with pytest.raises(LLMConfigError, match=r"nsplan\[hf\]"):
        model.complete(LLMRequest(prompt="hi"))


@pytest.mark.slow
@pytest.mark.skipif(
    not _HAVE_TORCH,
    reason="torch and transformers are not installed (optional extra: pip install 'nsplan[hf]')",
)
def test_real_transformers_model(tmp_path: Path) -> None:
    """A tiny randomly initialised Llama, saved locally, generates with tiled finite logprobs."""
    import transformers

    config = transformers.LlamaConfig(
        vocab_size=len(VOCAB) + 300,
        hidden_size=16,
        intermediate_size=32,
        num_hidden_layers=1,
        num_attention_heads=2,
        num_key_value_heads=1,
        max_position_embeddings=128,
    )
    transformers.LlamaForCausalLM(config).save_pretrained(tmp_path)
    tokenizer_json = importlib.util.find_spec("tokenizers")
    if tokenizer_json is None:
        pytest.skip("the tokenizers package is not installed")
    from tokenizers import Tokenizer, models, pre_tokenizers

    tok = Tokenizer(models.WordLevel({w: i for i, w in enumerate(VOCAB)}, unk_token="<eos>"))
    tok.pre_tokenizer = pre_tokenizers.Whitespace()
    fast = transformers.PreTrainedTokenizerFast(tokenizer_object=tok, eos_token="<eos>")
    fast.save_pretrained(tmp_path)
    model = make_model(f"hf:{tmp_path}?device=cpu")
    done = model.complete(LLMRequest(prompt="( pick", n=2, max_tokens=5, temperature=1.0))
    for sample in done.samples:
        pos = 0
        for token in sample.tokens:
            assert math.isfinite(token.logprob) and token.logprob <= 0
            assert token.offset == pos
            pos = token.end
        assert pos == len(sample.text)
