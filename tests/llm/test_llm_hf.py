"""The transformers backend: its decoding loop on NumPy (always), a real model (with the extra)."""

from __future__ import annotations

import copy
import importlib.util
import io
import json
import math
import shutil
import socket
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest

from llm.tiny_hf import CONTEXT, TinyLM
from nsplan.cli import main
from nsplan.errors import ConfigError, ContextOverflowError, LLMConfigError
from nsplan.llm import ChatMessage, FinishReason, LLMRequest, Sample, make_model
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


def test_without_numpy_the_spec_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--llm hf:DIR without the extra's numpy: LLMConfigError naming pip install 'nsplan[hf]'.

    ``sys.modules[name] = None`` makes Python's import of that name fail as if it were absent.
    """
    import sys

    monkeypatch.setitem(sys.modules, "numpy", None)
    monkeypatch.delitem(sys.modules, "nsplan.llm.hf", raising=False)
    monkeypatch.delitem(sys.modules, "nsplan.llm.hf_decode", raising=False)
    with pytest.raises(LLMConfigError, match=r"numpy is not installed.*pip install 'nsplan\[hf\]'"):
        make_model(f"hf:{tmp_path}")
    out, err = io.StringIO(), io.StringIO()
    assert main(["llm", "info", "--llm", f"hf:{tmp_path}"], out=out, err=err) == 2
    assert "nsplan[hf]" in err.getvalue() and "Traceback" not in err.getvalue()


_HAVE_TORCH = all(importlib.util.find_spec(m) for m in ("torch", "transformers"))


@pytest.mark.skipif(_HAVE_TORCH, reason="only meaningful when the hf extra is absent")
def test_without_the_extra_the_error_says_how_to_install(tmp_path: Path) -> None:
    """With torch/transformers absent, the first call names `pip install 'nsplan[hf]'`."""
    (tmp_path / "config.json").write_text("{}")
    (tmp_path / "model.safetensors").write_bytes(b"\0" * 8)
    model = HFModel(HFConfig(tmp_path))
    with pytest.raises(LLMConfigError, match=r"nsplan\[hf\]"):
        model.complete(LLMRequest(prompt="hi"))


# -- a tiny real model, built offline -------------------------------------------------------

_NEEDS_HF = pytest.mark.skipif(
    not (_HAVE_TORCH and importlib.util.find_spec("tokenizers")),
    reason="needs torch, transformers and tokenizers (optional extra: pip install 'nsplan[hf]')",
)

_Test = TypeVar("_Test", bound=Callable[..., None])


def _real_model(test: _Test) -> _Test:
    """Mark a test of the real backend: needs the extra, slow, offline, no deprecated calls.

    A FutureWarning about a deprecated argument is an error here: it names a call that a
    later transformers release will break.
    """
    marks = (
        _NEEDS_HF,
        pytest.mark.slow,
        pytest.mark.usefixtures("offline"),
        pytest.mark.filterwarnings("error:.*deprecated:FutureWarning"),
    )
    for mark in marks:
        test = mark(test)
    return test


@pytest.fixture
def offline(monkeypatch: pytest.MonkeyPatch) -> None:
    """Hub access off by the environment, and any connection beyond loopback refused."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("TRANSFORMERS_OFFLINE", "1")
    real_connect = socket.socket.connect

    def connect(self: socket.socket, address: Any) -> None:
        host = address[0] if isinstance(address, tuple) else str(address)
        if host not in ("127.0.0.1", "::1", "localhost") and self.family != socket.AF_UNIX:
            raise OSError(f"test is offline: refused connection to {address!r}")
        real_connect(self, address)

    monkeypatch.setattr(socket.socket, "connect", connect)


def _prompt_ids(lm: TinyLM, request: LLMRequest) -> list[int]:
    """Tokenize a request's prompt the way transformers itself does it."""
    if request.prompt is not None:
        return list(lm.tokenizer(request.prompt).input_ids)
    messages = [{"role": m.role, "content": m.content} for m in request.messages]
    return list(
        lm.tokenizer.apply_chat_template(
            messages, add_generation_prompt=True, tokenize=True, return_dict=False
        )
    )


def _spell(lm: TinyLM, ids: list[int]) -> str:
    """Decode ids to the text they spell (older transformers "clean up" spaces by default)."""
    return str(
        lm.tokenizer.decode(ids, skip_special_tokens=True, clean_up_tokenization_spaces=False)
    )


def _text_after(lm: TinyLM, context: list[int], ids: list[int]) -> str:
    """Return the text ``ids`` add after ``context`` when decoded together."""
    return _spell(lm, context + ids)[len(_spell(lm, context)) :]


def _check_against_logits(lm: TinyLM, request: LLMRequest, sample: Sample) -> list[int]:
    """Recover a sample's token ids and check its log-probabilities against fresh logits.

    At each position the candidates are the ids whose text, decoded after the prompt and the
    ids so far, is the token's text; the one whose log-probability is nearest the reported
    one is taken. Then one forward pass over prompt + completion, without a key/value cache,
    gives the reference log_softmax at every position.
    """
    import torch

    prompt = _prompt_ids(lm, request)
    ids: list[int] = []
    for token in sample.tokens:
        with torch.no_grad():
            logits = lm.model(torch.tensor([prompt + ids])).logits[0, -1]
        logprobs = torch.log_softmax(logits.double(), dim=-1)
        head = _spell(lm, prompt + ids)
        candidates = [
            v
            for v in range(len(lm.tokenizer))
            if _spell(lm, [*prompt, *ids, v])[len(head) :] == token.text
        ]
        assert candidates, f"no token spells {token.text!r}"
        ids.append(min(candidates, key=lambda v: abs(float(logprobs[v]) - token.logprob)))
    assert _text_after(lm, prompt, ids) == sample.text
    with torch.no_grad():
        logits = lm.model(torch.tensor([prompt + ids])).logits[0]
    reference = torch.log_softmax(logits.double(), dim=-1)[len(prompt) - 1 : -1]
    expected = [float(reference[i, v]) for i, v in enumerate(ids)]
    got = [t.logprob for t in sample.tokens]
    assert np.max(np.abs(np.subtract(got, expected)), initial=0.0) < 1e-4, (got, expected)
    return ids


def _greedy(lm: TinyLM, request: LLMRequest) -> list[int]:
    """Decode greedily by full forward passes (no cache) until EOS or max_tokens."""
    import torch

    prompt = _prompt_ids(lm, request)
    eos = set(lm.model.generation_config.eos_token_id)
    ids: list[int] = []
    while len(ids) < request.max_tokens:
        with torch.no_grad():
            nxt = int(lm.model(torch.tensor([prompt + ids])).logits[0, -1].argmax())
        if nxt in eos:
            break
        ids.append(nxt)
    return ids


def _assert_tiled(sample: Sample) -> None:
    """The sample's tokens tile its text exactly, with finite log-probabilities <= 0."""
    assert sample.fallbacks == () and sample.has_logprobs
    position = 0
    for token in sample.tokens:
        assert math.isfinite(token.logprob) and token.logprob <= 0.0
        assert token.offset == position
        assert sample.text[token.offset : token.end] == token.text
        position = token.end
    assert position == len(sample.text)


_CHAT = (ChatMessage("system", "You write PDDL plans."), ChatMessage("user", "stack a on b"))


@_real_model
@pytest.mark.parametrize("kind", ["prompt", "chat"])
def test_real_model_samples_carry_the_logits_log_probabilities(tiny_lm: TinyLM, kind: str) -> None:
    """n samples, raw or chat: tokens tile the text; log-probs equal log_softmax of the logits."""
    base = LLMRequest(prompt="(:action pick-up") if kind == "prompt" else LLMRequest(_CHAT)
    for temperature in (1.0, 0.7):  # log-probs stay those of the model (temperature 1)
        request = replace(base, n=3, max_tokens=12, temperature=temperature, seed=5)
        done = make_model(f"hf:{tiny_lm.path}?device=cpu").complete(request)
        assert [s.index for s in done.samples] == [0, 1, 2] and done.fallbacks == ()
        assert len(set(done.texts)) > 1, "three seeded samples should not all be equal"
        for sample in done.samples:
            _assert_tiled(sample)
            assert sample.usage.prompt_tokens == len(_prompt_ids(tiny_lm, request))
            assert sample.usage.completion_tokens == len(sample.tokens)
            _check_against_logits(tiny_lm, request, sample)


@_real_model
def test_real_model_temperature_zero_is_greedy_and_deterministic(tiny_lm: TinyLM) -> None:
    """At temperature 0 every sample, whatever its seed, is the argmax path of the model."""
    model = make_model(f"hf:{tiny_lm.path}")
    for request in (
        LLMRequest(prompt="(:goal (and", n=2, max_tokens=12, temperature=0.0, seed=1),
        LLMRequest(messages=_CHAT, n=2, max_tokens=12, temperature=0.0, seed=2),
    ):
        done = model.complete(request)
        assert done.texts[0] == done.texts[1]
        ids = _greedy(tiny_lm, request)
        assert done.texts[0] == _text_after(tiny_lm, _prompt_ids(tiny_lm, request), ids)
        assert _check_against_logits(tiny_lm, request, done.samples[0]) == ids


@_real_model
def test_real_model_stop_strings_and_max_tokens(tiny_lm: TinyLM) -> None:
    """max_tokens caps a sample (finish 'length'); a stop string cuts it (finish 'stop')."""
    model = make_model(f"hf:{tiny_lm.path}")
    capped = model.complete(LLMRequest(prompt="(on", n=6, max_tokens=5, seed=3))
    for sample in capped.samples:
        if sample.finish_reason is FinishReason.LENGTH:
            assert len(sample.tokens) == 5
        else:  # an end-of-sequence token came first
            assert sample.finish_reason is FinishReason.STOP and len(sample.tokens) < 5
    assert FinishReason.LENGTH in {s.finish_reason for s in capped.samples}

    greedy = LLMRequest(prompt="(put-down", max_tokens=16, temperature=0.0)
    full = model.complete(greedy).samples[0]
    assert len(full.text) >= 8, f"the greedy sample is too short to cut: {full.text!r}"
    stops = (full.text[6:8], full.text[3:5])
    cut = full.text[: min(full.text.find(s) for s in stops)]  # the first stop string to appear
    stopped = model.complete(replace(greedy, stop=stops)).samples[0]
    assert stopped.text == cut and stopped.finish_reason is FinishReason.STOP
    _assert_tiled(stopped)
    # The tokens before the cut are the same tokens, with the same log-probabilities.
    assert [t.logprob for t in stopped.tokens] == [t.logprob for t in full.tokens][
        : len(stopped.tokens)
    ]


@_real_model
def test_real_model_end_of_sequence_ids_come_from_the_generation_config(
    tiny_lm: TinyLM, tmp_path: Path
) -> None:
    """Any id generation_config.json lists ends the sample, unseen; the cache identity moves."""
    greedy = LLMRequest(prompt="(pick-up", max_tokens=12, temperature=0.0)
    ids = _greedy(tiny_lm, greedy)
    k = next(i for i in range(1, len(ids)) if ids[i] not in ids[:i])
    folder = tmp_path / "eos-copy"
    shutil.copytree(tiny_lm.path, folder)
    config_file = folder / "generation_config.json"
    generation = json.loads(config_file.read_text())
    generation["eos_token_id"] = [*generation["eos_token_id"], ids[k]]
    config_file.write_text(json.dumps(generation))
    model = make_model(f"hf:{folder}")
    sample = model.complete(greedy).samples[0]
    assert sample.finish_reason is FinishReason.STOP
    assert sample.text == _text_after(tiny_lm, _prompt_ids(tiny_lm, greedy), ids[:k])
    assert len(sample.tokens) == k
    original = make_model(f"hf:{tiny_lm.path}")
    assert model.identity.fingerprint != original.identity.fingerprint


@_real_model
def test_real_model_info_context_and_missing_chat_template(tiny_lm: TinyLM, tmp_path: Path) -> None:
    """info() reports the context and log-probs; overflow and a missing template are errors."""
    model = make_model(f"hf:{tiny_lm.path}?device=cpu")
    info = model.info()
    assert info.backend == "hf" and info.model == tiny_lm.path.name
    assert info.context_size == CONTEXT
    assert info.supports_logprobs is True and info.supports_n is True
    assert dict(info.details)["device"] == "cpu"
    with pytest.raises(ContextOverflowError, match="context of 64"):
        model.complete(LLMRequest(prompt="(stack a b)", max_tokens=CONTEXT))
    folder = tmp_path / "base-model"
    shutil.copytree(tiny_lm.path, folder)
    (folder / "chat_template.jinja").unlink(missing_ok=True)
    tokenizer_config = json.loads((folder / "tokenizer_config.json").read_text())
    tokenizer_config.pop("chat_template", None)
    (folder / "tokenizer_config.json").write_text(json.dumps(tokenizer_config))
    base = make_model(f"hf:{folder}")
    with pytest.raises(LLMConfigError, match="no chat template"):
        base.complete(LLMRequest(messages=_CHAT))
    assert base.complete(LLMRequest(prompt="(stack", max_tokens=3)).samples[0].tokens


@_real_model
def test_real_model_runs_a_bfloat16_checkpoint_in_float32_unless_told(
    tiny_lm: TinyLM, tmp_path: Path
) -> None:
    """dtype=auto computes in float32 whatever the checkpoint holds; dtype=bfloat16 does not."""
    import torch

    half = copy.deepcopy(tiny_lm.model).to(torch.bfloat16)
    folder = tmp_path / "bf16"
    half.save_pretrained(folder)
    tiny_lm.tokenizer.save_pretrained(folder)
    # The float32 model with the rounded weights (its rotary tables stay float32, as on load).
    rounded = copy.deepcopy(tiny_lm.model)
    rounded.load_state_dict({k: v.float() for k, v in half.state_dict().items()})
    reference = TinyLM(folder, rounded, tiny_lm.tokenizer)
    request = LLMRequest(prompt="(unstack b", max_tokens=8, temperature=0.0)
    sample = make_model(f"hf:{folder}").complete(request).samples[0]
    _check_against_logits(reference, request, sample)
    coarse = make_model(f"hf:{folder}?dtype=bfloat16").complete(request).samples[0]
    with pytest.raises(AssertionError):
        _check_against_logits(reference, request, coarse)


@_real_model
def test_real_model_keeps_the_leading_space_of_a_sentencepiece_sample(
    tiny_sp_lm: TinyLM,
) -> None:
    """A Metaspace tokenizer drops a text's first space; the sample still starts with it."""
    request = LLMRequest(prompt="(stack a", n=6, max_tokens=6, seed=0)
    done = make_model(f"hf:{tiny_sp_lm.path}").complete(request)
    for sample in done.samples:
        _assert_tiled(sample)
        _check_against_logits(tiny_sp_lm, request, sample)
    assert any(text.startswith(" ") for text in done.texts), done.texts


def _run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@_real_model
def test_real_model_through_the_command_line(tiny_lm: TinyLM, tmp_path: Path) -> None:
    """`nsplan llm complete/info --llm hf:DIR`: the API's samples, cached the second time."""
    spec = f"hf:{tiny_lm.path}?device=cpu"
    cache = str(tmp_path / "llm.sqlite3")
    argv = ["llm", "complete", "stack a on b", "--llm", spec, "--system", "You write PDDL plans."]
    argv += ["-n", "2", "--max-tokens", "8", "--seed", "4", "--cache", cache, "--json"]
    code, out, err = _run_cli(*argv)
    assert code == 0, err
    data = json.loads(out)
    request = LLMRequest(messages=_CHAT, n=2, max_tokens=8, seed=4)
    direct = make_model(spec).complete(request)
    assert [s["text"] for s in data["samples"]] == list(direct.texts)
    expected = [s.to_record()["tokens"] for s in direct.samples]
    assert [s["tokens"] for s in data["samples"]] == expected
    assert data["cached_samples"] == 0 and data["fallbacks"] == []
    code, out, err = _run_cli(*argv)
    assert code == 0, err
    assert json.loads(out)["cached_samples"] == 2

    code, out, err = _run_cli(
        "llm", "complete", "(pick-up", "--raw", "--llm", spec, "--temperature", "0",
        "--max-tokens", "6", "--cache-mode", "off",
    )  # fmt: skip
    assert code == 0, err
    raw = LLMRequest(prompt="(pick-up", max_tokens=6, temperature=0.0)
    assert "=== sample 0" in out and "--- tokens" in out
    assert make_model(spec).complete(raw).texts[0] in out

    code, out, err = _run_cli("llm", "info", "--llm", spec, "--json")
    assert code == 0, err
    info = json.loads(out)
    assert info["backend"] == "hf" and info["context_size"] == CONTEXT
    assert info["supports_logprobs"] is True and info["details"]["device"] == "cpu"
    code, _, err = _run_cli(
        "llm", "complete", "x", "--raw", "--llm", spec, "--max-tokens", "100",
        "--cache-mode", "off",
    )  # fmt: skip
    assert code == 2 and "context" in err and "Traceback" not in err
