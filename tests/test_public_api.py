"""The public surface: what ``__all__`` promises is importable, and nothing private leaks."""

from __future__ import annotations

import importlib

import pytest

PACKAGES = ["nsplan", "nsplan.model", "nsplan.pddl", "nsplan.pipeline", "nsplan.grammars"]


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_exist_and_are_public(name: str) -> None:
    """Every name in __all__ exists, is public, and __all__ has no duplicates."""
    module = importlib.import_module(name)
    exported = module.__all__
    assert len(exported) == len(set(exported))
    for item in exported:
        assert hasattr(module, item), f"{name}.{item} is in __all__ but missing"
        assert not item.startswith("_") or item == "__version__"


def test_library_never_prints_or_exits() -> None:
    """Only nsplan.cli may print or call sys.exit (STYLE: quiet library)."""
    from pathlib import Path

    root = Path(importlib.import_module("nsplan").__file__).parent  # type: ignore[arg-type]
    offenders = []
    for path in root.rglob("*.py"):
        if "cli" in path.relative_to(root).parts or path.name == "__main__.py":
            continue
        text = path.read_text()
        for needle in ("print(", "sys.exit(", "exit("):
            for line in text.splitlines():
                stripped = line.strip()
                if stripped.startswith(needle) or f" {needle}" in stripped:
                    if not stripped.startswith("#") and '"' + needle not in stripped:
                        offenders.append(f"{path.name}: {stripped}")
    assert not offenders, offenders
