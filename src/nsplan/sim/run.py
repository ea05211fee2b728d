"""Run a validated plan on simulated robots and judge it by the physical outcome.

The plan is validated first (a plan the validator rejects is refused with its message), then
translated into a checked robot program, and the program's call list is interpreted by the
scene's primitives; no program text is executed. Success is decided by reading facts back
from the simulated world, not by trusting that the primitives did what they were told.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from nsplan.domains import identify
from nsplan.errors import ConfigError, InvalidPlanError
from nsplan.model import Atom, Plan, Task, atom_str, validate
from nsplan.robot import Call, translate
from nsplan.sim.camera import Camera, bounding_boxes
from nsplan.sim.media import key_frame_indices, write_png, write_video
from nsplan.sim.outcome import SimFailure, SimOutcome
from nsplan.sim.world import ExecutionFailure, RenderSettings, World

DEFAULT_STEP_TIME_LIMIT_S = 60.0
#: Video frames per simulated second: below 1 a primitive gets no frame, and far above the
#: renderer's rate (120) a run spends minutes rendering frames nobody can tell apart.
FPS_RANGE = (1.0, 120.0)
SCENE_SIZE = (640, 480)


@dataclass(frozen=True, slots=True)
class Perception:
    """What the simulator's camera and ground truth say about the initial scene."""

    image: Path
    boxes: tuple[dict[str, Any], ...]
    description: str
    facts: frozenset[Atom]

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "image": str(self.image),
            "boxes": list(self.boxes),
            "description": self.description,
            "facts": sorted(atom_str(a) for a in self.facts),
        }


class Scene(Protocol):
    """What every simulated scene offers to ``simulate``."""

    def execute(self, call: Call, following: Call | None = None) -> None:
        """Carry out one primitive call (``following`` is the next one), or raise."""
        ...

    def read_back(self) -> frozenset[Atom]:
        """Read the PDDL facts from the simulated world."""
        ...

    def describe(self, facts: frozenset[Atom]) -> str:
        """Describe the scene in words (the simulator's ground truth)."""
        ...

    def top_camera(self, size: tuple[int, int]) -> Camera:
        """Return the top-down perception camera."""
        ...

    def bodies(self) -> dict[int, str]:
        """Map body ids to object names, for bounding boxes."""
        ...

    def park(self) -> None:
        """Move robots out of the way after the last primitive."""
        ...


_BLOCKS_DOMAINS = ("blocksworld-new", "blocksworld")
_KINEMATIC_DOMAINS = ("gripper-new", "gripper", "barman-new", "barman")


def _no_scene(task: Task) -> ConfigError:
    return ConfigError(
        f"no simulated scene for domain {task.domain_name!r}: the simulator has Blocksworld(-new), "
        "Gripper(-new) and Barman(-new)"
    )


def _make_scene(
    world: World, task: Task, arms: int, positions: Mapping[str, tuple[float, float]] | None
) -> Scene:
    domain = identify(task.domain)
    if domain in _BLOCKS_DOMAINS:
        from nsplan.sim.blocks import BlocksScene

        return BlocksScene(world, task, arms=arms, positions=positions)
    if domain in _KINEMATIC_DOMAINS:
        from nsplan.sim.scenes import make_kinematic_scene

        return make_kinematic_scene(world, task, domain)
    raise _no_scene(task)


def simulate(
    task: Task,
    plan: Plan,
    out_dir: Path,
    *,
    video: bool = True,
    arms: int = 1,
    step_time_limit_s: float = DEFAULT_STEP_TIME_LIMIT_S,
    seed: int = 0,
    fps: float = 6.0,
    size: tuple[int, int] = (400, 300),
    positions: Mapping[str, tuple[float, float]] | None = None,
) -> SimOutcome:
    """Execute ``plan`` in PyBullet and write the run's images, video and ``outcome.json``.

    ``positions`` overrides table positions of the blocks scene (x, y in metres), e.g. to
    put one out of reach. ``seed`` is recorded only: the simulation is deterministic (no
    randomness is drawn), which the reading of the brief's signature keeps for later scenes.
    """
    if arms not in (1, 2):
        raise ConfigError(f"arms must be 1 or 2, not {arms}")
    if not (math.isfinite(step_time_limit_s) and step_time_limit_s > 0):
        raise ConfigError(f"the step time limit must be positive, not {step_time_limit_s}")
    if not (math.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        low, high = FPS_RANGE
        raise ConfigError(f"fps must lie in {low:g}..{high:g} frames per second, not {fps}")
    report = validate(task, plan)
    if not report.valid:
        raise InvalidPlanError(f"refusing to simulate: {report.describe()}")
    program = translate(task, plan)
    if identify(task.domain) not in _BLOCKS_DOMAINS + _KINEMATIC_DOMAINS:
        raise _no_scene(task)
    before = _existing(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        started = time.monotonic()
        world = World(RenderSettings(video=video, fps=fps, size=size))
        try:
            return _run(
                task,
                program.calls,
                out_dir,
                world,
                arms,
                step_time_limit_s,
                seed,
                started,
                positions,
            )
        finally:
            world.close()
    except BaseException:
        _remove_new(out_dir, before)  # an error or a signal leaves no half-written run
        raise


def _existing(out_dir: Path) -> frozenset[str] | None:
    """Return the names already in ``out_dir``, or None when it does not exist yet."""
    if not out_dir.is_dir():
        return None
    return frozenset(p.name for p in out_dir.iterdir())


def _remove_new(out_dir: Path, before: frozenset[str] | None) -> None:
    """Remove what a failed run wrote: the whole folder if it made it, else its new files."""
    if before is None:
        shutil.rmtree(out_dir, ignore_errors=True)
        return
    for path in out_dir.iterdir():
        if path.name not in before:
            if path.is_dir():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)


def _run(
    task: Task,
    calls: tuple[Call, ...],
    out_dir: Path,
    world: World,
    arms: int,
    limit_s: float,
    seed: int,
    started: float,
    positions: Mapping[str, tuple[float, float]] | None,
) -> SimOutcome:
    scene = _make_scene(world, task, arms, positions)
    files = _perceive(scene, world, out_dir)
    initial = scene.describe(scene.read_back())
    if world.render.video:
        world.frames.append(world.snapshot())
    failure: SimFailure | None = None
    executed = 0
    for index, call in enumerate(calls):
        world.start_primitive(limit_s)
        try:
            scene.execute(call, calls[index + 1] if index + 1 < len(calls) else None)
        except ExecutionFailure as exc:
            failure = SimFailure(index, f"{call[0]}({', '.join(call[1])})", str(exc))
            break
        executed += 1
    world.stop_primitive()
    if failure is None:
        world.start_primitive(limit_s)
        try:
            scene.park()
        except ExecutionFailure:
            pass  # parking is cosmetic; the verdict comes from the read-back below
        world.stop_primitive()
    facts = scene.read_back()
    unmet = task.unmet_goals(facts)
    if world.render.video:
        world.frames.append(world.snapshot())
        files.append(write_video(out_dir, world.frames, world.render.fps))
        for rank, i in enumerate(key_frame_indices(len(world.frames))):
            name = f"keyframe_{rank + 1}.png"
            write_png(out_dir / name, world.frames[i])
            files.append(name)
    files.append("outcome.json")
    outcome = SimOutcome(
        domain=identify(task.domain) or task.domain_name,
        goal_holds=failure is None and not unmet,
        facts=facts,
        unmet_goals=unmet,
        failure=failure,
        steps_executed=executed,
        steps_total=len(calls),
        sim_time_s=world.sim_time,
        wall_time_s=time.monotonic() - started,
        frames=len(world.frames),
        files=tuple(files),
        scene_description=initial,
    )
    record: dict[str, Any] = outcome.to_record() | {"seed": seed, "arms": arms}
    (out_dir / "outcome.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return outcome


def perceive(
    task: Task, out_dir: Path, *, arms: int = 1, size: tuple[int, int] = SCENE_SIZE
) -> Perception:
    """Build the task's initial scene and write what the formulation stage can start from.

    ``scene.png`` is the top-down camera image (for a multimodal model), ``boxes.json`` the
    objects' boxes in it, ``scene.txt`` the ground-truth description; the returned facts
    are read back from the simulated world, so they can be compared with the problem's
    initial state.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    world = World(RenderSettings(video=False))
    try:
        scene = _make_scene(world, task, arms, None)
        _perceive(scene, world, out_dir, size)
        facts = scene.read_back()
    finally:
        world.close()
    boxes = json.loads((out_dir / "boxes.json").read_text(encoding="utf-8"))["objects"]
    return Perception(
        image=out_dir / "scene.png",
        boxes=tuple(boxes),
        description=(out_dir / "scene.txt").read_text(encoding="utf-8").strip(),
        facts=facts,
    )


def _perceive(
    scene: Scene, world: World, out_dir: Path, size: tuple[int, int] = SCENE_SIZE
) -> list[str]:
    """Write the top-down image, its object boxes and the ground-truth scene description."""
    camera = scene.top_camera(size)
    rgb, mask = camera.render(world.pb, world.client)
    write_png(out_dir / "scene.png", world.with_labels(rgb, camera))
    boxes = {
        "image": "scene.png",
        "width": camera.width,
        "height": camera.height,
        "source": "simulator segmentation mask (as an open-vocabulary detector would report)",
        "objects": bounding_boxes(mask, scene.bodies()),
    }
    (out_dir / "boxes.json").write_text(json.dumps(boxes, indent=2) + "\n", encoding="utf-8")
    text = scene.describe(scene.read_back())
    (out_dir / "scene.txt").write_text(text + "\n", encoding="utf-8")
    return ["scene.png", "boxes.json", "scene.txt"]
