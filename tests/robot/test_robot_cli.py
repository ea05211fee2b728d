"""``nsplan robot-program`` and ``nsplan simulate`` through ``main(argv)``."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from nsplan.cli.main import main
from nsplan.domains import get_domain


def write_problem(tmp_path: Path, name: str = "blocksworld-new", n: int = 3) -> tuple[str, ...]:
    """Write a generated problem, its domain and its witness plan; return the three paths."""
    domain = get_domain(name)
    problem = domain.generate(n=n, seed=0)
    (tmp_path / "domain.pddl").write_text(domain.domain_pddl)
    (tmp_path / "problem.pddl").write_text(problem.problem_pddl)
    (tmp_path / "plan.txt").write_text("\n".join(domain.witness_plan(problem)) + "\n")
    return tuple(str(tmp_path / f) for f in ("domain.pddl", "problem.pddl", "plan.txt"))


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, out, err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("name", ["blocksworld-new", "gripper-new", "barman-new"])
def test_robot_program_writes_a_checked_program(tmp_path: Path, name: str) -> None:
    """-o writes the program; it is valid Python over the domain's primitives."""
    domain, problem, plan = write_problem(tmp_path, name, 2 if name != "blocksworld-new" else 3)
    target = tmp_path / "robot.py"
    code, out, _ = run(["robot-program", domain, problem, plan, "-o", str(target)])
    assert code == 0
    assert f"translator domain ({name})" in out
    compile(target.read_text(), str(target), "exec")  # parses; never executed
    plan_lines = Path(plan).read_text().split()
    assert target.read_text().count("  # ") == len([x for x in plan_lines if x.startswith("(")])


def test_robot_program_json_and_generic(tmp_path: Path) -> None:
    """--json prints the record; --translator generic uses one primitive per schema."""
    domain, problem, plan = write_problem(tmp_path)
    code, out, _ = run(
        ["robot-program", domain, problem, plan, "--translator", "generic", "--json"]
    )
    assert code == 0
    record = json.loads(out)
    assert record["translator"] == "generic"
    assert "pick_up(b, p)" in record["primitives"]


def test_robot_program_refuses_an_invalid_plan(tmp_path: Path) -> None:
    """An invalid plan is unusable input (exit 2) with the validator's message."""
    domain, problem, plan = write_problem(tmp_path)
    Path(plan).write_text("(stack b1 b2)\n")
    code, _, err = run(["robot-program", domain, problem, plan])
    assert code == 2
    assert "refusing to translate: plan invalid: step 1 (stack b1 b2)" in err


def test_llm_options_need_the_llm_translator(tmp_path: Path) -> None:
    """--fallback without --translator llm is a usage error."""
    domain, problem, plan = write_problem(tmp_path)
    code, _, err = run(["robot-program", domain, problem, plan, "--fallback"])
    assert code == 2 and "--translator llm only" in err


def test_simulate_refuses_an_invalid_plan(tmp_path: Path) -> None:
    """simulate validates first: exit 2 and nothing written."""
    domain, problem, plan = write_problem(tmp_path)
    Path(plan).write_text("(pick-up b1 t1)\n")
    code, _, err = run(["simulate", domain, problem, "--plan", plan, "--out", str(tmp_path / "s")])
    assert code == 2 and "refusing to simulate" in err
    assert not (tmp_path / "s").exists()


def test_simulate_runs_and_reports_the_physical_verdict(tmp_path: Path) -> None:
    """A valid Gripper-new plan runs headless; exit 0 and outcome.json says the goal holds."""
    pytest.importorskip("pybullet", reason="the simulator needs the sim extra")
    domain, problem, plan = write_problem(tmp_path, "gripper-new", 2)
    out_dir = tmp_path / "sim"
    code, out, _ = run(
        ["simulate", domain, problem, "--plan", plan, "--out", str(out_dir), "--no-video"]
    )
    assert code == 0, out
    assert "goal holds" in out
    assert json.loads((out_dir / "outcome.json").read_text())["goal_holds"] is True
