"""``nsplan solve`` through ``main(argv, out, err)``: output, plan files and exit codes."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from nsplan.cli.main import main
from nsplan.model import read_plan, validate
from nsplan.pddl import load_task
from planners.planner_support import BLOCKS_DOMAIN, DATA, SHARED, fake_environ


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(["solve", *argv], out, err)
    return code, out.getvalue(), err.getvalue()


IPC_CASES = [
    ("blocksworld", "probBLOCKS-5-0.pddl"),
    ("gripper", "prob02.pddl"),
    ("barman", "pfile01-001.pddl"),
]


@pytest.mark.parametrize("domain, problem", IPC_CASES, ids=[d for d, _ in IPC_CASES])
def test_solves_ipc_instances_with_lama_first(
    fd_driver: Path, tmp_path: Path, domain: str, problem: str
) -> None:
    """`nsplan solve` writes a valid IPC plan file and prints status, length, cost, time."""
    d, p = SHARED / "ipc" / domain / "domain.pddl", SHARED / "ipc" / domain / problem
    plan_file = tmp_path / "out.plan"
    code, out, _ = run(str(d), str(p), "--alias", "lama-first", "-o", str(plan_file))
    assert code == 0
    plan = read_plan(plan_file)
    report = validate(load_task(d, p), plan)
    assert report.valid
    assert "status: solved-satisficing" in out
    assert f"length: {len(plan)}" in out and f"cost: {report.cost}" in out
    assert "time: " in out


@pytest.mark.parametrize("planner", ["bfs", "gbfs"])
def test_reference_planners_and_json(tmp_path: Path, planner: str) -> None:
    """--json prints one record with the plan and the plan file name."""
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    plan_file = tmp_path / "p.plan"
    code, out, _ = run(str(d), str(p), "--planner", planner, "--json", "-o", str(plan_file))
    record = json.loads(out)
    assert code == 0
    assert record["planner"] == planner and record["plan_file"] == str(plan_file)
    assert record["length"] == len(read_plan(plan_file)) == len(record["plan"])


def test_plan_is_printed_without_output_file() -> None:
    """Without -o the plan goes to stdout in IPC syntax."""
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    code, out, _ = run(str(d), str(p), "--planner", "bfs")
    assert code == 0 and "; cost = " in out and "(" in out


def test_unsolvable_exits_1(fd_driver: Path) -> None:
    """A proven-unsolvable problem exits 1 and says so."""
    code, out, _ = run(str(BLOCKS_DOMAIN), str(DATA / "unsolvable-cycle.pddl"))
    assert code == 1 and "status: unsolvable-proven" in out


def test_timeout_exits_1(fd_driver: Path) -> None:
    """A timeout is an unsolved problem: exit 1, status timeout."""
    code, out, _ = run(
        str(BLOCKS_DOMAIN),
        str(DATA / "blocks-14-hard.pddl"),
        "--search",
        "astar(blind())",
        "--time-limit",
        "1",
    )
    assert code == 1 and "status: timeout" in out


def test_rejected_search_string_is_bad_input(fd_driver: Path) -> None:
    """A --search string Fast Downward rejects is bad input (2, status 'unsupported': the
    planner rejected the input), with the planner's stderr."""
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    code, out, err = run(str(d), str(p), "--search", "astar(nonexistent())")
    assert code == 2 and "status: unsupported" in out
    assert "nonexistent" in err


@pytest.mark.parametrize(
    "extra",
    [
        ["--alias", "no-such-alias"],
        ["--planner", "bfs", "--alias", "lama-first"],
        ["--time-limit", "0"],
        ["--alias", "seq-opt-fdss-1", "--time-limit", "5"],
        ["--planner", "dijkstra"],
    ],
)
def test_bad_options_exit_2(extra: list[str]) -> None:
    """Unknown names, misplaced options and unusable limits are bad input."""
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    code, _, _ = run(str(d), str(p), *extra)
    assert code == 2


def test_missing_file_exits_2(tmp_path: Path) -> None:
    """An unreadable problem file is bad input."""
    code, _, err = run(str(BLOCKS_DOMAIN), str(tmp_path / "nope.pddl"), "--planner", "bfs")
    assert code == 2 and err


def test_missing_planner_exits_3_with_install_hint(tmp_path: Path) -> None:
    """A --fast-downward path that names nothing is a tool failure with the install hint."""
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    code, _, err = run(str(d), str(p), "--fast-downward", str(tmp_path / "fd.py"))
    assert code == 3 and "pip install up-fast-downward" in err


@pytest.mark.parametrize("code, exit_code", [(31, 2), (33, 2), (34, 2), (30, 3), (32, 3)])
def test_planner_rejection_is_bad_input_by_status(
    fake_driver: Path, monkeypatch: pytest.MonkeyPatch, code: int, exit_code: int
) -> None:
    """Fast Downward's input errors (31, 33, 34) come back as status 'unsupported', which
    the CLI maps to exit 2 whatever the planner; its crashes (30, 32) stay exit 3."""
    spec = fake_environ(fake_driver.parent, exit=code, stderr="rejected here\n")
    monkeypatch.setenv("FAKE_FD_SPEC", spec["FAKE_FD_SPEC"])
    d, p = SHARED / "blocksworld" / "domain.pddl", SHARED / "blocksworld" / "p01.pddl"
    result_code, out, err = run(str(d), str(p), "--fast-downward", str(fake_driver), "--json")
    assert result_code == exit_code
    status = json.loads(out)["status"]
    assert status == ("unsupported" if exit_code == 2 else "error")
    assert "rejected here" in err
