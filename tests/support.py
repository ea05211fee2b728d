"""Helpers shared by tests (importable as ``support`` thanks to pytest's pythonpath)."""

from __future__ import annotations

from pathlib import Path

from nsplan.model import Task
from nsplan.pddl import load_task

DATA = Path(__file__).parent / "data"

#: (domain folder, problem stem) of every fixture that has a known-valid plan.
FIXTURES = [
    ("blocksworld", "p01"),
    ("blocksworld", "p02"),
    ("gripper", "p01"),
    ("logistics", "p01"),
    ("lights", "p01"),
    ("briefcase", "p01"),
]


def fixture_paths(domain: str, problem: str) -> tuple[Path, Path, Path]:
    """Return the domain, problem and plan paths of a fixture."""
    folder = DATA / domain
    return folder / "domain.pddl", folder / f"{problem}.pddl", folder / f"{problem}.plan"


def fixture_task(domain: str, problem: str) -> Task:
    """Load a fixture's task."""
    d, p, _ = fixture_paths(domain, problem)
    return load_task(d, p)
