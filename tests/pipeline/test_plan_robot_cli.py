"""`nsplan plan --code/--simulate`: the validated plan becomes a checked program and a run."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from nsplan.cli import main
from nsplan.domains import get_domain


def _problem(tmp_path: Path) -> tuple[str, str]:
    d = get_domain("blocksworld-new")
    (tmp_path / "domain.pddl").write_text(d.domain_pddl)
    (tmp_path / "p.pddl").write_text(d.generate(3, 0, 0).problem_pddl)
    return str(tmp_path / "domain.pddl"), str(tmp_path / "p.pddl")


def test_code_writes_the_checked_robot_program(tmp_path: Path) -> None:
    """--code writes one primitive call per step of the validated plan."""
    dom, prob = _problem(tmp_path)
    out = io.StringIO()
    argv = ["plan", dom, prob, "--method", "symbolic", "--decomposer", "agenda"]
    code = main(
        [*argv, "-o", str(tmp_path / "plan.txt"), "--code", str(tmp_path / "robot.py")],
        out,
        io.StringIO(),
    )
    assert code == 0, out.getvalue()
    program = (tmp_path / "robot.py").read_text()
    steps = (tmp_path / "plan.txt").read_text().splitlines()
    calls = [line for line in program.splitlines() if line.startswith(("pick(", "place("))]
    assert len(calls) == len([s for s in steps if s.startswith("(")]) > 0
    assert "robot program:" in out.getvalue()


@pytest.mark.slow
def test_simulate_runs_the_plan_and_checks_the_goal(tmp_path: Path) -> None:
    """--simulate executes the plan on the simulated arm; the goal holds physically."""
    pytest.importorskip("pybullet", reason="the sim extra (pybullet) is needed")
    dom, prob = _problem(tmp_path)
    out = io.StringIO()
    argv = ["plan", dom, prob, "--method", "symbolic", "--decomposer", "agenda"]
    code = main(
        [*argv, "-o", str(tmp_path / "plan.txt"), "--simulate", str(tmp_path / "sim")],
        out,
        io.StringIO(),
    )
    assert code == 0, out.getvalue()
    outcome = json.loads((tmp_path / "sim" / "outcome.json").read_text())
    assert outcome["goal_holds"] is True
    assert "goal holds" in out.getvalue()


def test_fd_alone_with_an_optimal_alias_reports_an_optimal_plan(tmp_path: Path) -> None:
    """`fd` (seq-opt) through the pipeline keeps Fast Downward's proof of optimality."""
    from nsplan.pddl import parse_task
    from nsplan.pipeline import make_method
    from nsplan.planners import Budget, Status

    d = get_domain("gripper-new")
    task = parse_task(d.domain_pddl, d.generate(2, 0, 0).problem_pddl)
    optimal = make_method("fd:alias=seq-opt-lmcut").solve(task, Budget(time_s=60))
    assert optimal.status is Status.SOLVED_OPTIMAL
    greedy = make_method("fd:alias=lama-first").solve(task, Budget(time_s=60))
    assert greedy.status is Status.SOLVED_SATISFICING
