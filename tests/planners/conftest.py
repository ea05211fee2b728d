"""Fixtures for the planner tests: per-test work-dir roots that must end up empty."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from nsplan.errors import PlannerNotFoundError
from nsplan.planners import FastDownward, locate_fast_downward
from planners.planner_support import write_fake_driver


@pytest.fixture
def workdir_root(tmp_path: Path) -> Iterator[Path]:
    """A directory for the planners' temp dirs; the test fails if anything is left in it."""
    root = tmp_path / "planner-tmp"
    root.mkdir()
    yield root
    leftovers = sorted(p.name for p in root.iterdir())
    assert leftovers == [], f"temporary files left behind: {leftovers}"


@pytest.fixture(scope="session")
def fd_driver() -> Path:
    """The real Fast Downward driver; tests needing it are skipped, with the reason, if absent."""
    try:
        return locate_fast_downward(environ={})
    except PlannerNotFoundError as exc:
        pytest.skip(f"Fast Downward not installed: {exc}")


@pytest.fixture
def make_fd(fd_driver: Path, workdir_root: Path) -> Callable[..., FastDownward]:
    """Build real Fast Downward planners whose temp dirs go under ``workdir_root``."""

    def build(*args: Any, **kwargs: Any) -> FastDownward:
        return FastDownward(*args, driver=fd_driver, workdir_root=workdir_root, **kwargs)

    return build


@pytest.fixture
def fake_driver(tmp_path: Path) -> Path:
    """A fake driver script that exits, writes and prints as a spec says."""
    folder = tmp_path / "fake"
    folder.mkdir()
    return write_fake_driver(folder)
