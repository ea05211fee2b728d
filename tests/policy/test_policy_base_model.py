"""The base model for training: converted from the GGUF once, then read from the cache."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from nsplan.policy.base_model import _keep, base_model_cache, load_base_model

_HAVE_TRAINING = all(importlib.util.find_spec(m) for m in ("torch", "peft", "transformers"))
needs_training = pytest.mark.skipif(not _HAVE_TRAINING, reason="needs torch, peft, transformers")


@pytest.mark.slow
@pytest.mark.embedded
@needs_training
def test_the_converted_model_is_the_gguf_model(tmp_path: Path) -> None:
    import torch

    tok, model = load_base_model(cache=tmp_path)  # converts and keeps
    (folder,) = tmp_path.iterdir()
    assert (folder / "nsplan-converted").is_file() and (folder / "model.safetensors").is_file()
    tok2, model2 = load_base_model(cache=tmp_path)  # reads the kept folder
    one, two = model.state_dict(), model2.state_dict()
    assert one.keys() == two.keys() and all(torch.equal(one[k], two[k]) for k in one)
    text = tok.apply_chat_template(
        [{"role": "user", "content": "(pick ball1 rooma left)"}],
        add_generation_prompt=True,
        tokenize=False,
    )
    assert tok2(text)["input_ids"] == tok(text)["input_ids"]
    ids = torch.tensor([tok(text)["input_ids"]])
    with torch.no_grad():
        assert torch.equal(model(input_ids=ids).logits, model2(input_ids=ids).logits)
    assert not model2.training and model2.config.tie_word_embeddings


class _Tok:
    def save_pretrained(self, folder: str) -> None:
        (Path(folder) / "tokenizer.json").write_text("{}")
        raise OSError("disk full")


def test_a_failed_save_leaves_nothing_and_an_unwritable_cache_is_skipped(tmp_path: Path) -> None:
    _keep(_Tok(), object(), tmp_path / "m")
    assert list(tmp_path.iterdir()) == []  # neither the folder nor its half-written aside
    blocker = tmp_path / "file"
    blocker.write_text("")
    _keep(_Tok(), object(), blocker / "cache" / "m")  # its parent cannot be made: no error


def test_the_cache_follows_xdg() -> None:
    assert base_model_cache({"XDG_CACHE_HOME": "/x"}) == Path("/x/nsplan/base-models")
    assert base_model_cache({"XDG_CACHE_HOME": "rel"}).parts[-3:] == (
        ".cache",
        "nsplan",
        "base-models",
    )
