"""Write an adapter folder from a training run, in the format ``nsplan.llm.adapter`` reads.

An adapter folder holds ``adapter.gguf`` (the GGUF LoRA file llama.cpp loads) and
``manifest.json``: the adapter's SHA-256, the plan prompt it was trained on (the training
configuration's ``prompt``; v1 when it names none), the base model
it was trained for, the training configuration and the command that made it. Reading one
(the shipped adapter, the manifest check) belongs to the language-model layer, which loads
adapters at run time; this module only writes them, at training time.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from nsplan.llm.adapter import file_sha256

__all__ = ["write_adapter"]


def _recorded_result(manifest: Path, result: dict[str, Any]) -> dict[str, Any] | None:
    """Return the result an earlier manifest recorded for this checkpoint, if there is one.

    The same checkpoint is the same training steps and tokens; the training run's own
    result (its wall time, its command) says more than a re-export can read back.
    """
    try:
        old = json.loads(manifest.read_text("utf-8"))["result"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(old, dict):
        return None
    same = old.get("steps") == result.get("steps") and old.get("tokens") == result.get("tokens")
    return dict(old) if same else None


def _head_counts() -> tuple[int, int]:
    import gguf

    from nsplan.llm.embedded import find_embedded_model

    reader = gguf.GGUFReader(str(find_embedded_model()))

    def value(key: str) -> int:
        field = reader.fields[key]
        return int(field.parts[field.data[0]][0])

    return value("llama.attention.head_count"), value("llama.attention.head_count_kv")


def write_adapter(
    out: Path,
    config: dict[str, Any],
    examples: Path | None,
    result: dict[str, Any],
    *,
    reexport: bool = False,
) -> dict[str, Any]:
    """Export ``out/checkpoint`` to ``out/adapter.gguf`` and write ``out/manifest.json``.

    ``examples`` is read first, so an unreadable file is refused before anything is written.
    ``reexport`` (``nsplan policy export``) keeps the result the training run recorded for
    the same checkpoint, where ``result`` is only what the checkpoint holds.
    """
    from safetensors.torch import load_file

    from nsplan.llm.embedded import find_embedded_model
    from nsplan.policy.data import POLICY_PROMPT
    from nsplan.policy.export import export_gguf_lora
    from nsplan.policy.heldout import training_record, write_training_record

    record = None if examples is None else training_record(examples)
    state = load_file(str(out / "checkpoint" / "adapter_model.safetensors"))
    n_head, n_head_kv = _head_counts()
    target = export_gguf_lora(
        state, out / "adapter.gguf", alpha=config["alpha"], n_head=n_head, n_head_kv=n_head_kv
    )
    manifest: dict[str, Any] = {
        "name": out.resolve().name,
        "sha256": file_sha256(target),
        "prompt": config.get("prompt", POLICY_PROMPT),
        "base_model": find_embedded_model().name,
        "train": config,
        "result": result,
    }
    if examples is not None and record is not None:
        manifest["examples_sha256"] = file_sha256(examples)
        manifest["trained_sha256"] = write_training_record(out, record)
    previous = _recorded_result(out / "manifest.json", result) if reexport else None
    if previous is not None:
        manifest["result"] = previous
    tmp = out / "manifest.json.part"
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n", "utf-8")
    tmp.replace(out / "manifest.json")
    return manifest
