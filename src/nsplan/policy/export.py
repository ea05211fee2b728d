"""Write a trained LoRA adapter as a GGUF LoRA file that llama.cpp (xllamacpp) loads.

llama.cpp's adapter format: ``general.type = adapter``, ``adapter.type = lora``,
``adapter.lora.alpha``, and per adapted weight two tensors named after the base tensor,
``<name>.weight.lora_a`` (rank x n_in) and ``<name>.weight.lora_b`` (n_out x rank); llama.cpp
scales ``B @ A`` by ``alpha / rank``. Two details of the Llama conversion matter:

- GGUF names: ``model.layers.<i>.self_attn.q_proj`` is ``blk.<i>.attn_q``, and so on
  (``_GGUF_NAMES``);
- llama.cpp's converter permutes the rows of the query and key weights (rotary embedding
  layout; transformers undoes it when it reads a GGUF). ``W + B A`` stays consistent only if
  ``B``'s rows get the same permutation, so ``lora_b`` of q and k is permuted here.

A test checks the result end to end: the same prompt's token log-probabilities through
transformers + peft and through llama.cpp + this file agree.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError

__all__ = ["export_gguf_lora"]

_GGUF_NAMES = {
    "self_attn.q_proj": "attn_q",
    "self_attn.k_proj": "attn_k",
    "self_attn.v_proj": "attn_v",
    "self_attn.o_proj": "attn_output",
    "mlp.gate_proj": "ffn_gate",
    "mlp.up_proj": "ffn_up",
    "mlp.down_proj": "ffn_down",
}
_KEY = re.compile(r"layers\.(\d+)\.(\w+\.\w+)\.lora_([AB])\.weight$")


def _permute(weights: Any, n_head: int) -> Any:
    """llama.cpp's q/k row permutation (its ``convert_hf_to_gguf`` ``permute``)."""
    rows = weights.shape[0]
    return (
        weights.reshape(n_head, 2, rows // n_head // 2, *weights.shape[1:])
        .swapaxes(1, 2)
        .reshape(weights.shape)
    )


def export_gguf_lora(
    state: Mapping[str, Any],
    out: Path,
    *,
    alpha: float,
    n_head: int,
    n_head_kv: int,
    name: str = "nsplan policy",
) -> Path:
    """Write ``state`` (peft's adapter state dict of torch tensors) to ``out`` as GGUF."""
    import gguf
    import numpy as np

    pairs: dict[tuple[int, str], dict[str, Any]] = {}
    for key, tensor in state.items():
        m = _KEY.search(key)
        if m is None or m.group(2) not in _GGUF_NAMES:
            raise ConfigError(f"cannot map adapter tensor {key!r} to a llama.cpp tensor")
        pairs.setdefault((int(m.group(1)), m.group(2)), {})[m.group(3)] = (
            tensor.detach().float().cpu().numpy()
        )
    if not pairs:
        raise ConfigError("the adapter holds no LoRA tensor")
    tmp = out.with_name(out.name + ".part")
    writer = gguf.GGUFWriter(str(tmp), "llama")
    writer.add_string("general.type", "adapter")
    writer.add_string("general.name", name)
    writer.add_string("adapter.type", "lora")
    writer.add_float32("adapter.lora.alpha", float(alpha))
    for (layer, module), ab in sorted(pairs.items()):
        if set(ab) != {"A", "B"}:
            raise ConfigError(f"layer {layer} {module}: lora_A or lora_B is missing")
        b = ab["B"]
        if module == "self_attn.q_proj":
            b = _permute(b, n_head)
        elif module == "self_attn.k_proj":
            b = _permute(b, n_head_kv)
        base = f"blk.{layer}.{_GGUF_NAMES[module]}.weight"
        writer.add_tensor(f"{base}.lora_a", np.ascontiguousarray(ab["A"], dtype=np.float16))
        writer.add_tensor(f"{base}.lora_b", np.ascontiguousarray(b, dtype=np.float16))
    writer.write_header_to_file()
    writer.write_kv_data_to_file()
    writer.write_tensors_to_file()
    writer.close()
    tmp.replace(out)
    return out
