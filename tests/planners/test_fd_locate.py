"""Finding fast-downward.py: explicit path, then $FAST_DOWNWARD, then the installed wheel."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.errors import PlannerNotFoundError
from nsplan.planners import locate_fast_downward


def test_explicit_file_and_directory(fake_driver: Path) -> None:
    """An explicit path may name the script or a directory holding fast-downward.py."""
    assert locate_fast_downward(fake_driver, environ={}) == fake_driver.resolve()
    real_name = fake_driver.parent / "fast-downward.py"
    real_name.write_text("")
    assert locate_fast_downward(fake_driver.parent, environ={}) == real_name.resolve()


def test_explicit_path_beats_environment(fake_driver: Path, tmp_path: Path) -> None:
    """--fast-downward wins over $FAST_DOWNWARD."""
    env = {"FAST_DOWNWARD": str(tmp_path / "nowhere.py")}
    assert locate_fast_downward(fake_driver, environ=env) == fake_driver.resolve()


def test_environment_variable(fake_driver: Path) -> None:
    """$FAST_DOWNWARD is used when no explicit path is given."""
    env = {"FAST_DOWNWARD": str(fake_driver)}
    assert locate_fast_downward(environ=env) == fake_driver.resolve()


@pytest.mark.parametrize("via", ["explicit", "env"])
def test_missing_override_is_an_error_not_a_fallback(tmp_path: Path, via: str) -> None:
    """A path that names nothing fails with an install hint instead of using another copy."""
    missing = tmp_path / "missing" / "fast-downward.py"
    with pytest.raises(PlannerNotFoundError, match="pip install up-fast-downward"):
        if via == "explicit":
            locate_fast_downward(missing, environ={})
        else:
            locate_fast_downward(environ={"FAST_DOWNWARD": str(missing)})


def test_installed_package_is_found_without_importing_it(fd_driver: Path) -> None:
    """The wheel's driver is found through its file list; up_fast_downward is not imported.

    Checked in a fresh interpreter: other tests import unified-planning, which imports it.
    """
    assert fd_driver.name == "fast-downward.py"
    assert (fd_driver.parent / "builds" / "release" / "bin" / "downward").is_file()
    probe = (
        "import sys\n"
        "from nsplan.planners import locate_fast_downward\n"
        "print(locate_fast_downward(environ={}))\n"
        "assert 'up_fast_downward' not in sys.modules, 'imported up_fast_downward'\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == fd_driver


def test_not_installed_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the package the error names the pip command and the override options."""

    def no_dist(name: str) -> object:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", no_dist)
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    with pytest.raises(PlannerNotFoundError) as info:
        locate_fast_downward(environ={})
    message = str(info.value)
    assert "pip install up-fast-downward" in message
    assert "--fast-downward" in message and "FAST_DOWNWARD" in message
    assert isinstance(info.value, FileNotFoundError)
