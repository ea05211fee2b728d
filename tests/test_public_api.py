"""The public surface: what ``__all__`` promises is importable, and nothing private leaks."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: Every package under src/nsplan, found on disk so that a new package is covered unasked.
PACKAGES = sorted(
    ".".join(init.parent.relative_to(SRC).parts)
    for init in SRC.joinpath("nsplan").rglob("__init__.py")
)


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_exist_and_are_public(name: str) -> None:
    """Every package has ``__all__``; each name in it exists and is public, none twice."""
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and not exc.name.startswith("nsplan"):
            pytest.skip(f"{name} needs the optional dependency {exc.name}")
        raise
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__ (STYLE: new packages get __all__)"
    assert len(exported) == len(set(exported)), f"{name}.__all__ has duplicates"
    for item in exported:
        assert hasattr(module, item), f"{name}.{item} is in __all__ but missing"
        assert not item.startswith("_") or item == "__version__", f"{name}.{item} is private"


def test_every_package_is_found() -> None:
    """The discovery sees the packages this suite is known to have (guards the glob)."""
    assert {"nsplan", "nsplan.cli", "nsplan.model", "nsplan.pddl", "nsplan.domains"} <= set(
        PACKAGES
    )


def test_library_never_prints_or_exits() -> None:
    """Only nsplan.cli may print or call sys.exit (STYLE: quiet library)."""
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


def test_one_serialiser_name() -> None:
    """A result type serialises with ``to_record()``; no new to_json/to_dict/as_dict appears."""
    import ast

    root = Path(importlib.import_module("nsplan").__file__).parent  # type: ignore[arg-type]
    found = set()
    for path in sorted(root.rglob("*.py")):
        for cls in ast.walk(ast.parse(path.read_text())):
            if not isinstance(cls, ast.ClassDef):
                continue
            for item in cls.body:
                if isinstance(item, ast.FunctionDef) and item.name in (
                    "to_json",
                    "to_dict",
                    "as_dict",
                    "as_json",
                    "record",
                ):
                    found.add(f"{path.relative_to(root).as_posix()}:{cls.name}.{item.name}")
    found.discard("llm/accounting.py:UsageLedger.record")  # a verb: adds a call to the ledger
    assert not found, sorted(found)
