"""The shipped adapter, an adapter's identity, and writing one from a training run.

An adapter folder holds ``adapter.gguf`` (the GGUF LoRA file llama.cpp loads) and
``manifest.json``: the adapter's SHA-256, the plan prompt it was trained on, the base model
it was trained for, the training configuration and the command that made it. The shipped
adapter lives in the package (``nsplan/policy/adapters/<name>/``); ``--llm embedded`` loads
it, ``--llm 'embedded?adapter=none'`` runs the base model, ``?adapter=DIR`` another one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from nsplan.errors import LLMConfigError

__all__ = [
    "SHIPPED_ADAPTER",
    "AdapterInfo",
    "load_adapter",
    "shipped_adapter_dir",
    "write_adapter",
]

#: The folder name of the adapter shipped in the package and loaded by default.
SHIPPED_ADAPTER = "smollm2-plan-v1"


@dataclass(frozen=True, slots=True)
class AdapterInfo:
    """An adapter file and what its manifest says about it."""

    path: Path
    name: str
    sha256: str
    prompt: str
    scale: float = 1.0

    @property
    def identity(self) -> str:
        """Return ``name@sha256[:16]``, what cache keys and records carry."""
        return f"{self.name}@{self.sha256[:16]}"


def shipped_adapter_dir() -> Path:
    """Return the folder of the shipped adapter (package data)."""
    return Path(str(resources.files("nsplan.policy").joinpath(f"adapters/{SHIPPED_ADAPTER}")))


def load_adapter(folder: Path, scale: float = 1.0) -> AdapterInfo:
    """Read an adapter folder's manifest; the file's hash must match it."""
    from nsplan.policy.export import file_sha256

    manifest = folder / "manifest.json"
    gguf_file = folder / "adapter.gguf"
    if not manifest.is_file() or not gguf_file.is_file():
        raise LLMConfigError(
            f"{folder} is no adapter folder (it needs adapter.gguf and manifest.json); "
            "train one with `nsplan policy train`, or run the base model with "
            "--llm 'embedded?adapter=none'"
        )
    try:
        data = json.loads(manifest.read_text("utf-8"))
        sha, prompt, name = str(data["sha256"]), str(data["prompt"]), str(data["name"])
    except (OSError, ValueError, KeyError) as exc:
        raise LLMConfigError(f"{manifest} is not a readable adapter manifest: {exc}") from exc
    actual = file_sha256(gguf_file)
    if actual != sha:
        raise LLMConfigError(
            f"{gguf_file} does not match its manifest (sha256 {actual[:12]}, manifest "
            f"{sha[:12]}): re-export it with `nsplan policy export {folder}`"
        )
    return AdapterInfo(gguf_file, name, sha, prompt, scale)


def _head_counts() -> tuple[int, int]:
    import gguf

    from nsplan.llm.embedded import find_embedded_model

    reader = gguf.GGUFReader(str(find_embedded_model()))

    def value(key: str) -> int:
        field = reader.fields[key]
        return int(field.parts[field.data[0]][0])

    return value("llama.attention.head_count"), value("llama.attention.head_count_kv")


def write_adapter(
    out: Path, config: dict[str, Any], examples: Path | None, result: dict[str, Any]
) -> dict[str, Any]:
    """Export ``out/checkpoint`` to ``out/adapter.gguf`` and write ``out/manifest.json``."""
    from safetensors.torch import load_file

    from nsplan.llm.embedded import find_embedded_model
    from nsplan.policy.data import POLICY_PROMPT
    from nsplan.policy.export import export_gguf_lora, file_sha256

    state = load_file(str(out / "checkpoint" / "adapter_model.safetensors"))
    n_head, n_head_kv = _head_counts()
    target = export_gguf_lora(
        state, out / "adapter.gguf", alpha=config["alpha"], n_head=n_head, n_head_kv=n_head_kv
    )
    manifest: dict[str, Any] = {
        "name": out.resolve().name,
        "sha256": file_sha256(target),
        "prompt": POLICY_PROMPT,
        "base_model": find_embedded_model().name,
        "train": config,
        "result": result,
    }
    if examples is not None:
        manifest["examples_sha256"] = file_sha256(examples)
    tmp = out / "manifest.json.part"
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n", "utf-8")
    tmp.replace(out / "manifest.json")
    return manifest
