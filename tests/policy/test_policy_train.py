"""Training: batches are padded with the loss on the reply only; a run resumes its checkpoint."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.llm import ChatMessage
from nsplan.policy.example_file import TrainingExample, write_examples

_HAVE_TRAINING = all(importlib.util.find_spec(m) for m in ("torch", "peft", "transformers"))
needs_training = pytest.mark.skipif(not _HAVE_TRAINING, reason="needs torch, peft, transformers")


@needs_training
def test_a_batch_is_padded_and_only_the_reply_is_learned() -> None:
    from nsplan.policy.train import _tensors

    ids, labels, mask = _tensors([([5, 6, 7, 8], 2), ([9, 10], 1)], pad_id=0)
    assert ids.tolist() == [[5, 6, 7, 8], [9, 10, 0, 0]]
    assert labels.tolist() == [[-100, -100, 7, 8], [-100, 10, -100, -100]]
    assert mask.tolist() == [[1, 1, 1, 1], [1, 1, 0, 0]]


def _examples(path: Path) -> Path:
    made = [
        TrainingExample(
            "plan",
            "gripper-new",
            2,
            1000,
            i,
            0,
            (ChatMessage("user", f"Plan {i}: move ball{i}."),),
            f"(pick ball{i} rooma left)",
        )
        for i in range(3)
    ]
    write_examples(path, made)
    return path


@pytest.mark.slow
@pytest.mark.embedded
@needs_training
def test_a_tiny_run_trains_and_resumes(tmp_path: Path) -> None:
    from nsplan.policy.train import TrainConfig, train

    cfg = TrainConfig(
        examples=_examples(tmp_path / "examples.jsonl"),
        out=tmp_path / "run",
        tokens=60,
        rank=2,
        alpha=4,
        batch_tokens=256,
        warmup_steps=1,
        threads=1,
    )
    first = train(cfg)
    assert first.steps >= 1 and first.tokens >= 60 and first.resumed_from_step == 0
    assert (first.checkpoint / "adapter_model.safetensors").is_file()
    longer = train(dataclasses.replace(cfg, tokens=first.tokens + 60))
    assert longer.resumed_from_step == first.steps and longer.steps > first.steps


class _Loaded(Exception):
    """Raised by a stand-in for the base model's load: training got past its checks."""


@needs_training
def test_a_checkpoint_of_another_configuration_is_refused_before_the_model_loads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import json

    from nsplan.policy import train as train_module
    from nsplan.policy.train import TrainConfig, _comparable, train

    cfg = TrainConfig(
        examples=_examples(tmp_path / "examples.jsonl"), out=tmp_path / "run", tokens=60
    )
    ckpt = cfg.out / "checkpoint"
    ckpt.mkdir(parents=True)
    state = {"config": _comparable(cfg), "step": 1, "tokens": 60, "loss": 1.0}
    (ckpt / "state.json").write_text(json.dumps(state))

    def load(*_: object, **__: object) -> None:
        raise _Loaded

    monkeypatch.setattr(train_module, "load_base_model", load)
    with pytest.raises(ConfigError, match="another configuration"):
        train(dataclasses.replace(cfg, rank=4))
    with pytest.raises(_Loaded):  # the same configuration (a longer budget) goes on to load
        train(dataclasses.replace(cfg, tokens=120))
