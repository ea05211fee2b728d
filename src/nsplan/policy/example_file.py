"""The training examples file: one ``TrainingExample`` (a prompt and its target) a JSON line.

Apart from the data generation (``nsplan.policy.data``), so that training reads its examples
without importing the planners and pipeline that made them.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError
from nsplan.llm import ChatMessage

__all__ = ["TrainingExample", "read_examples", "write_examples"]


@dataclass(frozen=True, slots=True)
class TrainingExample:
    """One prompt and the reply the policy should give, with where it came from.

    ``content`` is the content hash of the (sub-)problem the example is about, so a training
    set can be checked against held-out problems; ``""`` in files written before it existed.
    """

    task: str
    domain: str
    n: int
    seed: int
    index: int
    part: int
    messages: tuple[ChatMessage, ...]
    target: str
    content: str = ""

    @property
    def key(self) -> str:
        """Return a short stable identity (domain, size, seed, index, task, part)."""
        return f"{self.domain}/n{self.n}/s{self.seed}/i{self.index}/{self.task}/{self.part}"

    def to_record(self) -> dict[str, Any]:
        """Return the JSON form (one line of ``examples.jsonl``)."""
        return {
            "task": self.task,
            "domain": self.domain,
            "n": self.n,
            "seed": self.seed,
            "index": self.index,
            "part": self.part,
            "messages": [{"role": m.role, "content": m.content} for m in self.messages],
            "target": self.target,
            "content": self.content,
        }

    @classmethod
    def from_record(cls, data: dict[str, Any]) -> TrainingExample:
        """Read the form ``to_record`` writes."""
        return cls(
            task=str(data["task"]),
            domain=str(data["domain"]),
            n=int(data["n"]),
            seed=int(data["seed"]),
            index=int(data["index"]),
            part=int(data["part"]),
            messages=tuple(ChatMessage(m["role"], m["content"]) for m in data["messages"]),
            target=str(data["target"]),
            content=str(data.get("content", "")),
        )


def write_examples(path: Path, examples: Iterable[TrainingExample]) -> tuple[int, str]:
    """Write examples as JSON lines (atomically); return their count and SHA-256."""
    digest = hashlib.sha256()
    tmp = path.with_name(path.name + ".part")
    count = 0
    try:
        with tmp.open("w", encoding="utf-8") as fh:
            for ex in examples:
                line = json.dumps(ex.to_record(), sort_keys=True) + "\n"
                digest.update(line.encode())
                fh.write(line)
                count += 1
    except BaseException:  # an error or Ctrl-C leaves no half-written file behind
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)
    return count, digest.hexdigest()


def read_examples(path: Path) -> list[TrainingExample]:
    """Read what ``write_examples`` wrote."""
    try:
        lines = path.read_text("utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read training examples {path}: {exc}") from exc
    out = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            out.append(TrainingExample.from_record(json.loads(line)))
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"{path}:{number}: not a training example ({exc})") from None
    return out
