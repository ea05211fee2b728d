"""Import PyBullet only when a simulation runs: it is an optional extra (``nsplan[sim]``)."""

from __future__ import annotations

from types import ModuleType

from nsplan.errors import ConfigError

INSTALL_HINT = "pip install 'nsplan[sim]' (pybullet, imageio, imageio-ffmpeg, pillow)"


def pybullet() -> ModuleType:
    """Return the ``pybullet`` module, or raise ``ConfigError`` saying how to install it."""
    try:
        import pybullet as pb
    except ImportError as exc:
        raise ConfigError(f"the simulator needs pybullet: {INSTALL_HINT}") from exc
    module: ModuleType = pb
    return module


def pybullet_data_path() -> str:
    """Return the directory of the robot models shipped with pybullet (``pybullet_data``)."""
    try:
        import pybullet_data
    except ImportError as exc:
        raise ConfigError(f"the simulator needs pybullet_data: {INSTALL_HINT}") from exc
    return str(pybullet_data.getDataPath())
