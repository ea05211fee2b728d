"""Pick the kinematic scene of a benchmark domain: Gripper(-new) or Barman(-new).

One table from domain name to scene class, read by one function (``_scene_for``), so that
the question "which scene draws this domain" has one answer in the simulator.
"""

from __future__ import annotations

from nsplan.errors import ConfigError
from nsplan.model import Task
from nsplan.sim.barman import BarmanScene
from nsplan.sim.gripper import GripperScene
from nsplan.sim.world import World

__all__ = ["make_kinematic_scene"]

_SCENES: dict[str, type[GripperScene] | type[BarmanScene]] = {
    "gripper": GripperScene,
    "gripper-new": GripperScene,
    "barman": BarmanScene,
    "barman-new": BarmanScene,
}


def _scene_for(domain_name: str) -> type[GripperScene] | type[BarmanScene] | None:
    """Return the scene class that draws benchmark domain ``domain_name``, or None."""
    return _SCENES.get(domain_name)


def make_kinematic_scene(world: World, task: Task, domain: str) -> GripperScene | BarmanScene:
    """Build the Gripper(-new) or Barman(-new) scene of ``task``, whose domain is ``domain``.

    ``domain`` is the benchmark domain's name; one without a kinematic scene is a
    ``ConfigError``.
    """
    scene = _scene_for(domain)
    if scene is None:
        raise ConfigError(f"no kinematic scene for domain {domain!r}")
    return scene(world, task)
