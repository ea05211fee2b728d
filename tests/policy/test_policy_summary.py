"""The evaluation's tables (benchmarks/policy_summary.py): distinct rows, witness lengths."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

_SCRIPT = Path(__file__).parents[2] / "benchmarks" / "policy_summary.py"


def _module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("policy_summary", _SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _sub(config: str, subgoals: str, digest: str, witness: int, pure: bool) -> dict[str, object]:
    return {
        "level": "sub",
        "config": config,
        "subgoals": subgoals,
        "domain": "gripper-new",
        "n": 4,
        "sub_hash": digest,
        "witness_length": witness,
        "pure": pure,
        "tree_solution": pure,
        "checked": 4,
        "applicable_share": 0.5,
        "part": 0,
    }


def test_sub_problems_count_once_by_witness_length_and_per_decomposer(tmp_path: Path) -> None:
    rows = [
        _sub("v2", "landmarks", "a", 1, True),
        _sub("v2", "landmarks", "a", 1, False),  # the same sub-problem again: counted once
        _sub("v2", "landmarks", "b", 4, False),
        _sub("v2", "landmarks", "c", 9, True),
        _sub("v1", "agenda", "a", 1, False),
    ]
    path = tmp_path / "r.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    text = _module().summary([path])
    assert "| v2 (landmarks) | 1/1 | - | - | 0/1 | - | 1/1 | 1/2 |" in text
    assert "| v1 | 0/1 | - | - | - | - | - | 0/1 |" in text
