"""The kinematic scene table and the import order of the toolkit and its scenes."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

pytest.importorskip("numpy", reason="the scenes need the sim extra: pip install 'nsplan[sim]'")

import nsplan.sim  # noqa: E402
from nsplan.errors import ConfigError  # noqa: E402
from nsplan.sim.barman import BarmanScene  # noqa: E402
from nsplan.sim.gripper import GripperScene  # noqa: E402
from nsplan.sim.scenes import _scene_for, make_kinematic_scene  # noqa: E402

SIM = Path(nsplan.sim.__file__).parent


@pytest.mark.parametrize(
    ("name", "scene"),
    [
        ("gripper", GripperScene),
        ("gripper-new", GripperScene),
        ("barman", BarmanScene),
        ("barman-new", BarmanScene),
    ],
)
def test_each_kinematic_domain_has_its_scene(name: str, scene: type) -> None:
    """Gripper(-new) and Barman(-new) each get their own scene, by domain name."""
    assert _scene_for(name) is scene


def test_a_domain_without_a_kinematic_scene_is_refused() -> None:
    """A name the table lacks is a ConfigError, never another domain's scene."""
    assert _scene_for("gripperish") is None
    with pytest.raises(ConfigError, match="gripperish"):
        make_kinematic_scene(None, None, "gripperish")  # type: ignore[arg-type]


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def test_the_toolkit_imports_no_scene() -> None:
    """Scenes import the toolkit; the toolkit imports no scene back, not even lazily."""
    toolkit = _imports(SIM / "kinematic.py")
    assert not toolkit & {"nsplan.sim.barman", "nsplan.sim.gripper", "nsplan.sim.scenes"}
    assert "nsplan.sim.scenes" not in _imports(SIM / "barman.py") | _imports(SIM / "gripper.py")
