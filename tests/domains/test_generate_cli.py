"""``nsplan generate`` through ``main(argv)``: files, bytes, sweep layout and exit codes."""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import pytest
from pddl.parser.problem import ProblemParser

from nsplan.cli.main import main


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(["generate", *argv], out, err)
    return code, out.getvalue(), err.getvalue()


def _tree(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_list_names_every_domain() -> None:
    """--list prints one line per registered domain."""
    code, out, _ = _run("--list")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == [
        "blocksworld-new",
        "gripper-new",
        "barman-new",
        "blocksworld",
        "gripper",
        "barman",
    ]


def test_generate_writes_domain_problems_and_records(tmp_path: Path) -> None:
    """DIR gets domain.pddl and, per problem, <name>.pddl plus a <name>.json record."""
    code, out, _ = _run(
        "blocksworld-new", "--n", "5", "--count", "3", "--seed", "7", "--out", str(tmp_path)
    )
    assert code == 0 and "wrote 3 blocksworld-new problems" in out
    files = sorted(p.name for p in tmp_path.iterdir())
    stems = [f"blocksworld-new-n05-s7-i{i:03d}" for i in range(3)]
    assert files == sorted(
        ["domain.pddl", *[f"{s}.pddl" for s in stems], *[f"{s}.json" for s in stems]]
    )
    record = json.loads((tmp_path / f"{stems[1]}.json").read_text())
    assert record["domain"] == "blocksworld-new"
    assert (record["n"], record["seed"], record["index"]) == (5, 7, 1)
    assert record["scene"].startswith("A robot arm") and record["goal"].startswith("Please")
    assert record["minimal_plan_length"] is None
    assert record["object_counts"]["block"] == 5
    ProblemParser()((tmp_path / f"{stems[1]}.pddl").read_text())


def test_generate_twice_gives_identical_bytes(tmp_path: Path) -> None:
    """The same command writes byte-identical files."""
    for run in ("a", "b"):
        assert (
            _run(
                "barman-new",
                "--n",
                "4",
                "--count",
                "4",
                "--seed",
                "3",
                "--out",
                str(tmp_path / run),
            )[0]
            == 0
        )
    assert _tree(tmp_path / "a") == _tree(tmp_path / "b")


def test_sweep_writes_the_paper_layout_quickly(tmp_path: Path) -> None:
    """--sweep writes OUT/<domain>/n<NN>/ for the paper sizes, 30 each, well under a minute."""
    started = time.perf_counter()
    code, out, _ = _run("--sweep", "--out", str(tmp_path))
    took = time.perf_counter() - started
    assert code == 0 and took < 60
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    sizes = {(s["domain"], s["n"]) for s in manifest["sets"]}
    expected = {("blocksworld-new", n) for n in range(3, 11)}
    expected |= {(d, n) for d in ("gripper-new", "barman-new") for n in range(2, 11)}
    assert sizes == expected
    for s in manifest["sets"]:
        folder = tmp_path / s["directory"]
        assert folder == tmp_path / s["domain"] / f"n{s['n']:02d}"
        assert len(s["problems"]) == 30
        assert (folder / "domain.pddl").is_file()
        assert all(
            (folder / f"{name}.pddl").is_file() and (folder / f"{name}.json").is_file()
            for name in s["problems"]
        )
    assert "wrote 780 problems" in out


def test_sweep_of_one_domain_with_a_smaller_count(tmp_path: Path) -> None:
    """--sweep DOMAIN_NAME --count K limits the sweep to one domain and K problems per size."""
    code, _, _ = _run("gripper", "--sweep", "--count", "2", "--out", str(tmp_path))
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gripper", "manifest.json"]
    assert len(list((tmp_path / "gripper" / "n02").glob("*.json"))) == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["nope", "--n", "3", "--out", "X"],
        ["blocksworld-new", "--out", "X"],
        ["blocksworld-new", "--n", "3"],
        ["--n", "3", "--out", "X"],
        ["blocksworld-new", "--n", "1", "--out", "X"],
        ["gripper-new", "--n", "3", "--count", "0", "--out", "X"],
        ["--sweep", "--n", "3", "--out", "X"],
    ],
)
def test_bad_input_exits_2_with_a_message(tmp_path: Path, argv: list[str]) -> None:
    """Unknown domains, missing or bad options are bad input: exit code 2 and a message."""
    argv = [str(tmp_path / a) if a == "X" else a for a in argv]
    code, _, err = _run(*argv)
    assert code == 2
    assert "error" in err


def test_unwritable_out_exits_2(tmp_path: Path) -> None:
    """An --out that cannot be created (a file is in the way) is bad input."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = _run("gripper-new", "--n", "2", "--out", str(blocker / "sub"))
    assert code == 2 and "cannot write" in err


def test_optimal_records_minimal_plan_lengths_for_small_n(tmp_path: Path) -> None:
    """--optimal fills minimal_plan_length for small problems (Fast Downward seq-opt-lmcut)."""
    from nsplan.errors import PlannerNotFoundError
    from nsplan.planners import make_planner

    try:
        make_planner("fd", alias="seq-opt-lmcut")
    except PlannerNotFoundError as exc:
        pytest.skip(f"Fast Downward not installed: {exc}")
    code, _, _ = _run(
        "gripper-new", "--n", "2", "--count", "2", "--out", str(tmp_path), "--optimal"
    )
    assert code == 0
    lengths = [
        json.loads(p.read_text())["minimal_plan_length"] for p in sorted(tmp_path.glob("*.json"))
    ]
    assert all(isinstance(x, int) and x > 0 for x in lengths)
