"""The embedded GGUF as a transformers model, converted once per machine and kept.

transformers reads a GGUF by de-quantising every tensor, several seconds to tens of seconds
for the 135M model on this machine, and every training run, export check and test paid it
again. The first load writes the converted model and tokenizer as a plain transformers
folder under the user's cache (``$XDG_CACHE_HOME/nsplan/base-models/``, else
``~/.cache/nsplan/base-models/``), named by the GGUF's SHA-256, so another file never
answers for it; later loads read that folder. The folder is written aside and renamed into
place, so a killed first load leaves nothing half-written and two loads at once are safe.
A cache that cannot be written costs nothing but the saving.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["base_model_cache", "load_base_model"]

#: Written last into a converted folder: the folder is complete when it exists.
_DONE = "nsplan-converted"
#: The weights file of a converted folder.
_WEIGHTS = "model.safetensors"


def base_model_cache(environ: Mapping[str, str] | None = None) -> Path:
    """Return the folder converted base models are kept in (XDG base-directory rules)."""
    from nsplan.llm.cache_file import user_cache_root

    return user_cache_root(environ) / "base-models"


def load_base_model(dtype: str = "float32", cache: Path | None = None) -> tuple[Any, Any]:
    """Load the embedded GGUF into transformers: (tokenizer, model), on the CPU."""
    import torch
    from transformers import AutoModelForCausalLM, AutoTokenizer

    from nsplan.llm.adapter import file_sha256
    from nsplan.llm.embedded import find_embedded_model

    path = find_embedded_model()
    folder = (cache or base_model_cache()) / f"{path.stem}-{file_sha256(path)[:16]}"
    if (folder / _DONE).is_file():
        from safetensors.torch import load_model
        from transformers import AutoConfig

        tok = AutoTokenizer.from_pretrained(str(folder))
        config = AutoConfig.from_pretrained(str(folder))
        model = AutoModelForCausalLM.from_config(config, dtype=torch.float32)  # type: ignore[no-untyped-call]
        load_model(model, str(folder / _WEIGHTS))
        return tok, model.to(getattr(torch, dtype)).eval()
    tok = AutoTokenizer.from_pretrained(str(path.parent), gguf_file=path.name)
    model = AutoModelForCausalLM.from_pretrained(
        str(path.parent), gguf_file=path.name, dtype=torch.float32
    )
    _keep(tok, model, folder)  # kept in float32 whatever this caller asked for
    return tok, model.to(getattr(torch, dtype))


def _keep(tok: Any, model: Any, folder: Path) -> None:
    """Save the converted pair into ``folder`` (aside, then one rename); never fail the load."""
    from safetensors.torch import save_model

    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        aside = Path(tempfile.mkdtemp(prefix=folder.name + ".", dir=folder.parent))
    except OSError:
        return
    try:
        tok.save_pretrained(str(aside))
        # transformers will not save a model read from a GGUF (it counts as quantised), so
        # the configuration and the weights (shared tensors once) are written directly.
        config = model.config.to_dict()
        config.pop("quantization_config", None)
        (aside / "config.json").write_text(json.dumps(config, indent=1))
        save_model(model, str(aside / _WEIGHTS))
        (aside / _DONE).write_text("converted from the embedded GGUF by nsplan\n")
        aside.rename(folder)
    except (OSError, ValueError, RuntimeError):  # a read-only or full disk, or another load
        pass  # renamed its folder first: this load still has its model
    finally:
        shutil.rmtree(aside, ignore_errors=True)
