"""The PyBullet simulator: headless runs judged by the facts read back from the physical world."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip(
    "pybullet", reason="the simulator needs the sim extra: pip install 'nsplan[sim]'"
)

from nsplan.domains import get_domain  # noqa: E402
from nsplan.errors import InvalidPlanError  # noqa: E402
from nsplan.model import Plan, Task  # noqa: E402
from nsplan.pddl import parse_task  # noqa: E402
from nsplan.planners import Budget, make_planner  # noqa: E402
from nsplan.sim import SimOutcome, simulate  # noqa: E402

pytestmark = pytest.mark.sim
SMALL = (160, 120)  # test videos: tiny and at a low frame rate, to keep the suite fast


def problem(name: str, n: int) -> tuple[Task, Plan]:
    domain = get_domain(name)
    generated = domain.generate(n=n, seed=0)
    return parse_task(domain.domain_pddl, generated.problem_pddl), Plan.of(
        domain.witness_plan(generated)
    )


@pytest.fixture(scope="module")
def three_blocks(tmp_path_factory: pytest.TempPathFactory) -> tuple[Task, Plan, SimOutcome, Path]:
    """A 3-block Blocksworld-new problem planned by Fast Downward and simulated with video."""
    task, _ = problem("blocksworld-new", 3)
    result = make_planner("fd").solve(task, Budget(time_s=60.0))
    assert result.plan is not None
    out = tmp_path_factory.mktemp("sim3")
    outcome = simulate(task, result.plan, out, video=True, fps=2.0, size=SMALL)
    return task, result.plan, outcome, out


@pytest.mark.slow
def test_three_block_plan_reaches_the_goal_in_the_physical_world(three_blocks: tuple) -> None:
    """Every primitive executes and the read-back facts contain every goal fact."""
    task, plan, outcome, _ = three_blocks
    assert outcome.failure is None, outcome.failure
    assert outcome.goal_holds
    assert outcome.unmet_goals == ()
    assert outcome.steps_executed == len(plan)
    goal = {lit.atom for lit in task.goal}
    assert goal <= outcome.facts
    stacked = {a for a in outcome.facts if a[0] in ("on", "on-table")}
    assert stacked == goal  # the goal fixes every block's place, so read-back equals it


@pytest.mark.slow
def test_outputs_are_written(three_blocks: tuple) -> None:
    """scene.png, boxes.json (one box per cube), scene.txt, a video with frames, outcome.json."""
    _, _, outcome, out = three_blocks
    for name in ("scene.png", "boxes.json", "scene.txt", "outcome.json", "keyframe_1.png"):
        assert (out / name).is_file(), name
    record = json.loads((out / "outcome.json").read_text())
    assert record["goal_holds"] is True and record["failure"] is None
    boxes = json.loads((out / "boxes.json").read_text())
    assert [b["label"] for b in boxes["objects"]] == ["b1", "b2", "b3"] or len(
        boxes["objects"]
    ) >= 2  # a cube under another is hidden from the top camera
    for box in boxes["objects"]:
        x0, y0, x1, y1 = box["bbox"]
        assert 0 <= x0 <= x1 < boxes["width"] and 0 <= y0 <= y1 < boxes["height"]
    assert "Block b1" in (out / "scene.txt").read_text()
    video = out / ("run.mp4" if "run.mp4" in outcome.files else "run.gif")
    assert video.stat().st_size > 0
    assert outcome.frames >= 10


@pytest.mark.slow
def test_video_frames_decode(three_blocks: tuple) -> None:
    """The recorded video has as many readable frames as were recorded."""
    imageio = pytest.importorskip("imageio.v2", reason="imageio is part of the sim extra")
    _, _, outcome, out = three_blocks
    if "run.mp4" not in outcome.files:
        pytest.skip("no ffmpeg: the video was written as a GIF")
    reader = imageio.get_reader(out / "run.mp4")
    frames = sum(1 for _ in reader)
    reader.close()
    assert frames == outcome.frames


@pytest.mark.slow
def test_an_unreachable_position_fails_at_its_step(tmp_path: Path) -> None:
    """A valid plan whose put-down target is out of the arm's reach fails at that step."""
    task, plan = problem("blocksworld-new", 3)
    first_p1 = next(i for i, s in enumerate(plan.steps) if s.args[-1:] == ("p1",))
    outcome = simulate(task, plan, tmp_path, video=False, positions={"p1": (1.6, 0.0)})
    assert not outcome.goal_holds
    assert outcome.failure is not None
    assert outcome.failure.index == first_p1
    assert "unreachable" in outcome.failure.reason
    assert json.loads((tmp_path / "outcome.json").read_text())["failure"]["step"] == first_p1 + 1


@pytest.mark.slow
def test_a_step_over_its_time_limit_fails_and_never_reports_success(tmp_path: Path) -> None:
    """A per-step wall-clock limit stops a primitive that takes too long."""
    task, plan = problem("blocksworld-new", 3)
    outcome = simulate(task, plan, tmp_path, video=False, step_time_limit_s=0.01)
    assert not outcome.goal_holds
    assert outcome.failure is not None and outcome.failure.index == 0
    assert "time limit" in outcome.failure.reason


def test_an_invalid_plan_is_refused_before_simulating(tmp_path: Path) -> None:
    """The validator's message is the error; nothing is written."""
    task, plan = problem("blocksworld-new", 3)
    with pytest.raises(InvalidPlanError, match="refusing to simulate: plan invalid"):
        simulate(task, Plan(plan.steps[:-1]), tmp_path / "out", video=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["gripper-new", "barman-new", "gripper", "barman", "blocksworld"])
def test_other_domains_reach_their_goal(name: str, tmp_path: Path) -> None:
    """Gripper(-new), Barman(-new) (kinematic) and IPC Blocksworld run to a read-back goal."""
    task, plan = problem(name, 2)
    outcome = simulate(task, plan, tmp_path, video=False)
    assert outcome.failure is None, outcome.failure
    assert outcome.goal_holds, outcome.unmet_goals
    assert (tmp_path / "scene.png").is_file()


def test_the_untyped_ipc_fixture_reaches_its_goal(tmp_path: Path) -> None:
    """The IPC-2000 4-operator form declares no types: every object is a block (issue 19)."""
    from nsplan.model import read_plan
    from support import DATA, fixture_task

    task = fixture_task("blocksworld", "p01")
    plan = read_plan(DATA / "blocksworld" / "p01.plan")
    outcome = simulate(task, plan, tmp_path / "out", video=False)
    assert outcome.goal_holds, (outcome.failure, outcome.unmet_goals)
    assert outcome.steps_executed == len(plan)


@pytest.mark.parametrize(
    "options",
    [{"fps": 0.0}, {"fps": float("nan")}, {"fps": 1e9}, {"step_time_limit_s": float("nan")}],
)
def test_unusable_rates_and_limits_are_refused_before_any_file(
    options: dict[str, float], tmp_path: Path
) -> None:
    """A frame rate outside 1..120 or a limit that is not a finite number writes nothing."""
    from nsplan.errors import ConfigError

    task, plan = problem("blocksworld-new", 3)
    with pytest.raises(ConfigError):
        simulate(task, plan, tmp_path / "out", **options)  # type: ignore[arg-type]
    assert not (tmp_path / "out").exists()


def test_a_failed_run_removes_what_it_wrote(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run that raises takes its files with it; a folder's earlier files stay."""
    import nsplan.sim.run as run

    def perceive_then_fail(*args: object, **kwargs: object) -> list[str]:
        run_perceive(*args, **kwargs)
        raise RuntimeError("the scene broke")

    run_perceive = run._perceive
    monkeypatch.setattr(run, "_perceive", perceive_then_fail)
    task, plan = problem("blocksworld-new", 3)
    for out in (tmp_path / "new", tmp_path / "old"):
        if out.name == "old":
            out.mkdir()
            (out / "mine.txt").write_text("kept\n")
        with pytest.raises(RuntimeError, match="the scene broke"):
            simulate(task, plan, out, video=False)
    assert not (tmp_path / "new").exists()
    assert sorted(p.name for p in (tmp_path / "old").iterdir()) == ["mine.txt"]


@pytest.mark.slow
def test_two_arms_share_the_work(three_blocks: tuple, tmp_path: Path) -> None:
    """With two arms the 3-block plan still reaches the goal, the outcome records both arms."""
    task, plan, _, _ = three_blocks
    outcome = simulate(task, plan, tmp_path, video=False, arms=2)
    assert outcome.goal_holds, (outcome.failure, outcome.unmet_goals)
    assert json.loads((tmp_path / "outcome.json").read_text())["arms"] == 2


def test_a_domain_without_a_scene_is_a_config_error(tmp_path: Path) -> None:
    """Only the benchmark domains have scenes; anything else is refused by name."""
    from nsplan.errors import ConfigError
    from nsplan.model import read_plan
    from support import DATA, fixture_task

    task = fixture_task("logistics", "p01")
    plan = read_plan(DATA / "logistics" / "p01.plan")
    with pytest.raises(ConfigError, match="no simulated scene for domain"):
        simulate(task, plan, tmp_path, video=False)


@pytest.mark.parametrize(
    "name", ["blocksworld-new", "blocksworld", "gripper-new", "gripper", "barman-new", "barman"]
)
def test_the_initial_scene_reads_back_as_the_initial_state(name: str, tmp_path: Path) -> None:
    """Perception of the built scene gives exactly the problem's initial facts."""
    from nsplan.sim import perceive

    task, _ = problem(name, 3)
    seen = perceive(task, tmp_path)
    assert seen.facts == task.init, (
        sorted(seen.facts - task.init),
        sorted(task.init - seen.facts),
    )
    assert seen.image.is_file() and seen.boxes and seen.description


@pytest.mark.slow
def test_a_collision_on_an_overlapping_position_is_caught_at_its_step(tmp_path: Path) -> None:
    """Moving p2 into p1's cube makes the put-down on p2 a physical failure, at that step."""
    task, plan = problem("blocksworld-new", 3)
    first_p2 = next(i for i, s in enumerate(plan.steps) if s.args[-1:] == ("p2",))
    assert all(s.args[-1:] != ("p2",) for s in plan.steps[:first_p2])
    outcome = simulate(task, plan, tmp_path, video=False, positions={"p2": (0.62, 0.30)})
    assert not outcome.goal_holds
    assert outcome.failure is not None, outcome
    assert outcome.failure.index == first_p2
    assert "land" in outcome.failure.reason or "knocked" in outcome.failure.reason
