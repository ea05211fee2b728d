"""The GGUF LoRA export: llama.cpp with the file computes what transformers + peft compute."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.policy.export import export_gguf_lora

pytestmark = [pytest.mark.slow, pytest.mark.embedded]

_MESSAGES = [
    {
        "role": "user",
        "content": "Write a plan, one action per line.\nDomain: blocksworld-new\n"
        "State: (clear b1) (on b1 b2)\nGoal: (on b2 b1)\nPlan:\n",
    }
]


def _llama_cpp(lora: Path | None) -> tuple[str, list[float]]:
    import xllamacpp

    from nsplan.llm.embedded import find_embedded_model

    params = xllamacpp.CommonParams()
    params.model.path = str(find_embedded_model())
    params.n_ctx = 512
    params.cpuparams.n_threads = 1
    params.warmup = False
    params.verbosity = -1
    params.hostnames = ["127.0.0.1"]
    params.port = 0
    if lora is not None:
        params.lora_adapters = [xllamacpp.CommonAdapterLoraInfo(str(lora), 1.0)]
    server = xllamacpp.Server(params)
    reply = server.handle_chat_completions(
        {
            "messages": _MESSAGES,
            "max_tokens": 16,
            "temperature": 0.0,
            "logprobs": True,
            "top_logprobs": 1,
        }
    )
    choice = reply["choices"][0]
    return choice["message"]["content"], [t["logprob"] for t in choice["logprobs"]["content"]]


def test_exported_adapter_agrees_with_peft(tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    peft = pytest.importorskip("peft")
    from nsplan.policy.train import TARGET_MODULES, load_base_model

    torch.manual_seed(0)
    tok, base = load_base_model()
    config = peft.LoraConfig(r=4, lora_alpha=8, target_modules=list(TARGET_MODULES))
    model = peft.get_peft_model(base, config)
    for name, p in model.named_parameters():
        if "lora_B" in name:  # peft starts B at 0: make the adapter matter, q and k most
            # (their rows are permuted in GGUF: a wrong permutation shows up as a 10x gap)
            torch.nn.init.normal_(p, std=0.3 if ("q_proj" in name or "k_proj" in name) else 0.06)
    model.eval()
    path = export_gguf_lora(
        peft.get_peft_model_state_dict(model),
        tmp_path / "adapter.gguf",
        alpha=8,
        n_head=base.config.num_attention_heads,
        n_head_kv=base.config.num_key_value_heads,
    )
    prompt = tok.apply_chat_template(_MESSAGES, add_generation_prompt=True, tokenize=False)
    prompt_ids = tok(prompt, add_special_tokens=False)["input_ids"]

    def peft_logprobs(text: str, adapter: bool) -> list[float]:
        ids = prompt_ids + tok(text, add_special_tokens=False)["input_ids"]
        with torch.no_grad():
            if adapter:
                logits = model(input_ids=torch.tensor([ids])).logits
            else:
                with model.disable_adapter():
                    logits = model(input_ids=torch.tensor([ids])).logits
        logp = torch.log_softmax(logits[0, len(prompt_ids) - 1 : -1], -1)
        return [float(logp[i, t]) for i, t in enumerate(ids[len(prompt_ids) :])]

    text, cpp = _llama_cpp(path)
    base_text, base_cpp = _llama_cpp(None)
    ours = peft_logprobs(text, adapter=True)
    assert len(ours) == len(cpp)
    gap = sum(abs(a - b) for a, b in zip(ours, cpp, strict=True)) / len(cpp)
    # Same weights up to llama.cpp's Q4_1 kernels (the base model alone differs as much).
    base_gap = sum(
        abs(a - b) for a, b in zip(peft_logprobs(base_text, False), base_cpp, strict=True)
    ) / len(base_cpp)
    assert gap < max(0.15, 3 * base_gap)
    # And the adapter does change the model: peft without it scores llama.cpp's text apart.
    off = peft_logprobs(text, adapter=False)
    assert sum(abs(a - b) for a, b in zip(off, cpp, strict=True)) / len(cpp) > 2 * gap


def test_export_refuses_tensors_it_cannot_map(tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    with pytest.raises(ConfigError, match="cannot map"):
        export_gguf_lora(
            {"model.embed_tokens.lora_A.weight": torch.zeros(2, 2)},
            tmp_path / "x.gguf",
            alpha=1,
            n_head=1,
            n_head_kv=1,
        )
    assert not (tmp_path / "x.gguf").exists()
