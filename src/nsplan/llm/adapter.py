"""Read LoRA adapters: the shipped one, an adapter folder's manifest, a bare GGUF LoRA file.

An adapter folder holds ``adapter.gguf`` (the GGUF LoRA file llama.cpp loads) and
``manifest.json``: the adapter's SHA-256, the plan prompt it was trained on, the base model
it was trained for, the training configuration and the command that made it. The shipped
adapter lives in the package (``nsplan/llm/adapters/<name>/``); ``--llm embedded`` loads it,
``--llm 'embedded?adapter=none'`` runs the base model, ``?adapter=NAME`` another shipped
one (``smollm2-plan-v1``, the first policy), ``?adapter=DIR`` an adapter folder.

Reading lives here, in the language-model layer that loads adapters; the policy trainer
(``nsplan policy``) writes folders in this format and imports these names, never the reverse.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from nsplan.errors import LLMConfigError

__all__ = [
    "SHIPPED_ADAPTER",
    "AdapterInfo",
    "file_sha256",
    "load_adapter",
    "resolve_adapter",
    "shipped_adapter_dir",
    "shipped_adapters",
]

#: The folder name of the adapter shipped in the package and loaded by default.
SHIPPED_ADAPTER = "smollm2-plan-v2"


@dataclass(frozen=True, slots=True)
class AdapterInfo:
    """An adapter file and what its manifest says about it.

    ``prompt`` is the plan prompt the adapter was trained on; None for a bare GGUF LoRA file,
    which has no manifest to say.
    """

    path: Path
    name: str
    sha256: str
    prompt: str | None
    scale: float = 1.0

    @property
    def identity(self) -> str:
        """Return ``name@sha256[:16]``, what cache keys and records carry."""
        return f"{self.name}@{self.sha256[:16]}"


def file_sha256(path: Path) -> str:
    """Return the SHA-256 of a file (the adapter's identity)."""
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def shipped_adapter_dir(name: str = SHIPPED_ADAPTER) -> Path:
    """Return the folder of a shipped adapter (package data); the default one unless named."""
    return Path(str(resources.files("nsplan.llm").joinpath(f"adapters/{name}")))


def shipped_adapters() -> tuple[str, ...]:
    """Return the names of the adapters shipped in the package (``adapter=NAME`` loads one)."""
    root = Path(str(resources.files("nsplan.llm").joinpath("adapters")))
    return tuple(sorted(p.name for p in root.iterdir() if (p / "manifest.json").is_file()))


def load_adapter(folder: Path, scale: float = 1.0) -> AdapterInfo:
    """Read an adapter folder's manifest; the file's hash must match it.

    Checked on every load, so that a damaged or re-exported file never answers under the
    identity (and cache entries) of the adapter its manifest names.
    """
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


def resolve_adapter(option: str, scale: float = 1.0) -> AdapterInfo | None:
    """Resolve an ``adapter=`` spec option: none, default, a shipped NAME, DIR or FILE.gguf.

    A bare GGUF LoRA file has no manifest: it is named by its file name and hash, and says
    nothing about a plan prompt.
    """
    if option == "none":
        return None
    if option == "default":
        folder = shipped_adapter_dir()
    elif option in shipped_adapters():
        folder = shipped_adapter_dir(option)
    else:
        folder = Path(option).expanduser()
    if folder.suffix == ".gguf" and folder.is_file():
        return AdapterInfo(folder, folder.name, file_sha256(folder), None, scale)
    return load_adapter(folder, scale)
