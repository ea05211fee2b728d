"""A tiny real transformers model, built offline: a BPE tokenizer trained on PDDL lines, a
chat template and a random 2-layer Llama, saved to a folder that ``hf:DIR`` loads.

Shared by the hf backend's tests and the backend contract suite (the session fixtures live
in conftest.py). torch, transformers and tokenizers are imported only when a model is built.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

HAVE_HF = all(importlib.util.find_spec(m) for m in ("torch", "transformers", "tokenizers"))
#: Skips a test that needs the optional hf extra, saying so.
NEEDS_HF = pytest.mark.skipif(
    not HAVE_HF,
    reason="needs torch, transformers and tokenizers (optional extra: pip install 'nsplan[hf]')",
)

PDDL_LINES = [
    "(define (domain blocksworld) (:requirements :strips))",
    "(:predicates (on ?x ?y) (ontable ?x) (clear ?x) (handempty) (holding ?x))",
    "(:action pick-up :parameters (?x) :precondition (and (clear ?x) (ontable ?x)))",
    "(:action stack :parameters (?x ?y) :effect (and (on ?x ?y) (not (holding ?x))))",
    "(pick-up a)",
    "(stack a b)",
    "(unstack b c)",
    "(put-down c)",
    "(:goal (and (on a b) (on b c)))",
]
SPECIALS = ["<pad>", "<s>", "</s>", "<|im_start|>", "<|im_end|>"]
CHAT_TEMPLATE = (
    "{{ bos_token }}{% for m in messages %}<|im_start|>{{ m['role'] }}\n"
    "{{ m['content'] }}<|im_end|>\n{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)
CONTEXT = 64


@dataclass(frozen=True)
class TinyLM:
    """A saved model folder and the in-memory model and tokenizer it was saved from."""

    path: Path
    model: Any
    tokenizer: Any


def build_tiny_lm(root: Path, *, sentencepiece: bool) -> TinyLM:
    """Train a BPE tokenizer on PDDL lines and save it with a random 2-layer Llama."""
    with pytest.MonkeyPatch.context() as mp:  # offline from the first import of the hub client
        mp.setenv("HF_HUB_OFFLINE", "1")
        mp.setenv("TRANSFORMERS_OFFLINE", "1")
        return _build_offline(root, sentencepiece=sentencepiece)


def _build_offline(root: Path, *, sentencepiece: bool) -> TinyLM:
    import torch
    import transformers
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, processors, trainers

    tok = Tokenizer(models.BPE())
    if sentencepiece:  # SentencePiece-style: spaces become '▁', the first one is dropped
        tok.pre_tokenizer = pre_tokenizers.Metaspace()
        tok.decoder = decoders.Metaspace()
    else:  # GPT-2-style byte-level; only the bytes of the (ASCII) lines get tokens
        tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
        tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=160, special_tokens=SPECIALS, show_progress=False)
    tok.train_from_iterator(PDDL_LINES * 4, trainer)
    tok.post_processor = processors.TemplateProcessing(
        single="<s> $A", special_tokens=[("<s>", tok.token_to_id("<s>"))]
    )
    tokenizer = transformers.PreTrainedTokenizerFast(
        tokenizer_object=tok,
        bos_token="<s>",
        eos_token="</s>",
        pad_token="<pad>",
        additional_special_tokens=["<|im_start|>", "<|im_end|>"],
    )
    tokenizer.chat_template = CHAT_TEMPLATE
    torch.manual_seed(0)
    config = transformers.LlamaConfig(
        vocab_size=len(tokenizer),
        hidden_size=32,
        intermediate_size=64,
        num_hidden_layers=2,
        num_attention_heads=4,
        num_key_value_heads=2,
        max_position_embeddings=CONTEXT,
        initializer_range=0.2,  # wider than the default, so the next-token distribution is not flat
        bos_token_id=tokenizer.bos_token_id,
        eos_token_id=[tokenizer.eos_token_id, tokenizer.convert_tokens_to_ids("<|im_end|>")],
        pad_token_id=tokenizer.pad_token_id,
    )
    model = transformers.LlamaForCausalLM(config).eval()
    model.save_pretrained(root)
    tokenizer.save_pretrained(root)
    return TinyLM(root, model, tokenizer)
