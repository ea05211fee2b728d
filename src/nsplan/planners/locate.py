"""Find the Fast Downward driver script (``fast-downward.py``).

Fast Downward comes from the ``up-fast-downward`` wheel, which ships the compiled search
binary next to the driver. The driver is found through the installed distribution's file
list rather than by importing ``up_fast_downward``: importing it pulls in unified-planning,
which nsplan does not otherwise need at run time.

Precedence: an explicit path (``--fast-downward``), then the ``FAST_DOWNWARD`` environment
variable, then the installed package. An explicit path or variable that names nothing is an
error, not a reason to fall back silently to another copy.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from nsplan.errors import PlannerNotFoundError
from nsplan.external.wheels import find_wheel_file

#: The environment variable that may point at a driver script or its directory.
ENV_VAR = "FAST_DOWNWARD"
DISTRIBUTION = "up-fast-downward"
DRIVER_NAME = "fast-downward.py"
_PACKAGE = "up_fast_downward"
_RELATIVE_SEARCH_BINARY = Path("builds") / "release" / "bin" / "downward"

INSTALL_HINT = (
    "install it with `pip install up-fast-downward==1.0.0` (it ships the compiled planner), "
    f"or point --fast-downward or the {ENV_VAR} environment variable at a fast-downward.py"
)


def locate_fast_downward(
    explicit: str | os.PathLike[str] | None = None,
    environ: Mapping[str, str] | None = None,
) -> Path:
    """Return the path of ``fast-downward.py``; raise ``PlannerNotFoundError`` with a hint.

    ``explicit`` and the environment variable may name the script itself or the directory
    holding it. ``environ`` defaults to ``os.environ``; tests pass their own mapping.
    """
    env = os.environ if environ is None else environ
    if explicit is not None:
        return _driver_at(Path(explicit), "--fast-downward")
    from_env = env.get(ENV_VAR)
    if from_env:
        return _driver_at(Path(from_env), f"{ENV_VAR}={from_env}")
    found = _driver_from_package()
    if found is None:
        raise PlannerNotFoundError(f"Fast Downward was not found: {INSTALL_HINT}")
    search = found.parent / _RELATIVE_SEARCH_BINARY
    if not search.is_file():
        raise PlannerNotFoundError(
            f"the {DISTRIBUTION} package at {found.parent} lacks its search binary {search}; "
            f"reinstall it: {INSTALL_HINT}"
        )
    return found


def _driver_at(path: Path, origin: str) -> Path:
    candidate = path / DRIVER_NAME if path.is_dir() else path
    if not candidate.is_file():
        raise PlannerNotFoundError(
            f"no Fast Downward driver at {candidate} (from {origin}); {INSTALL_HINT}"
        )
    return candidate.resolve()


def _driver_from_package() -> Path | None:
    """Look the driver up in the installed distribution, without importing the package."""
    return find_wheel_file(DISTRIBUTION, f"{_PACKAGE}/downward/{DRIVER_NAME}")
