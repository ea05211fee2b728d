"""Bad input to every command: one clear error line and the documented exit code, never a
traceback (issue 8 item 4); output that cannot be written is exit 3 (``> /dev/full``)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.cli import main
from nsplan.domains.base import MAX_N
from support import fixture_paths

SRC = Path(__file__).resolve().parents[2] / "src"
D, P, PLAN = (str(x) for x in fixture_paths("blocksworld", "p01"))


def _inputs(tmp: Path) -> dict[str, str]:
    """The bad inputs: a missing file, a folder, binary garbage and text that is not PDDL."""
    binary = tmp / "binary.pddl"
    binary.write_bytes(bytes(range(256)) * 4)
    text = tmp / "text.pddl"
    text.write_text("\x00\x01 ((( define ))) ;;\n")
    return {
        "missing": str(tmp / "missing.pddl"),
        "folder": str(tmp),
        "binary": str(binary),
        "text": str(text),
    }


CASES = [
    *[("validate", f"{kind}-{slot}") for kind in ("missing", "folder", "binary", "text")
      for slot in ("domain", "problem", "plan")],
    *[("solve", f"{kind}-{slot}") for kind in ("missing", "folder", "binary", "text")
      for slot in ("domain", "problem")],
    # `--time-limit inf` means no limit (tests/planners/test_limits.py), so it is not here.
    ("solve", "time-1e10"),
    ("solve", "memory-huge"),
    ("solve", "time-text"),
    ("generate", "out-under-a-file"),
    ("generate", "out-is-a-file"),
    ("generate", "domain-garbage"),
    ("generate", "n-huge"),
    ("generate", "n-zero"),
    ("generate", "count-huge"),
    ("generate", "seed-negative"),
    ("generate", "optimal-time-inf"),
    ("generate", "optimal-time-1e10"),
    ("generate", "optimal-time-nan"),
]  # fmt: skip


def _argv(command: str, case: str, tmp: Path) -> list[str]:
    bad = _inputs(tmp)
    if command in ("validate", "solve") and "-" in case and case.split("-")[0] in bad:
        kind, slot = case.split("-")
        paths = {"domain": D, "problem": P, "plan": PLAN, slot: bad[kind]}
        files = [paths["domain"], paths["problem"]] + (
            [paths["plan"]] if command == "validate" else []
        )
        return [command, *files] + (["--planner", "bfs"] if command == "solve" else [])
    a_file = tmp / "a-file"
    a_file.write_text("x")
    gen = ["generate", "blocksworld-new", "--out", str(tmp / "out")]
    return {
        "time-1e10": ["solve", D, P, "--time-limit", "1e10"],
        "memory-huge": ["solve", D, P, "--memory-limit", "99999999999999"],
        "time-text": ["solve", D, P, "--time-limit", "soon"],
        "out-under-a-file": ["generate", "blocksworld-new", "--n", "3", "--out", f"{a_file}/sub"],
        "out-is-a-file": ["generate", "blocksworld-new", "--n", "3", "--out", str(a_file)],
        "domain-garbage": ["generate", "\udcff\x00blocks", "--n", "3", "--out", str(tmp / "o")],
        "n-huge": [*gen, "--n", "99999999999999999999"],
        "n-zero": [*gen, "--n", "0"],
        "count-huge": [*gen, "--n", "3", "--count", "99999999999"],
        "seed-negative": [*gen, "--n", "3", "--seed", "-1"],
        "optimal-time-inf": [*gen, "--n", "3", "--optimal", "--optimal-time", "inf"],
        "optimal-time-1e10": [*gen, "--n", "3", "--optimal", "--optimal-time", "1e10"],
        "optimal-time-nan": [*gen, "--n", "3", "--optimal", "--optimal-time", "nan"],
    }[case]


@pytest.mark.parametrize(("command", "case"), CASES)
def test_bad_input_is_one_line_and_exit_2(command: str, case: str, tmp_path: Path) -> None:
    """Each bad input exits 2 with exactly one ``error:`` line on stderr, no traceback, and
    nothing half-written on stdout."""
    argv = _argv(command, case, tmp_path)
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, out=out, err=err)
    errors = [line for line in err.getvalue().splitlines() if "error:" in line]
    assert code == 2, (argv, code, err.getvalue())
    assert len(errors) == 1 and errors[0].startswith("nsplan"), err.getvalue()
    assert "Traceback" not in err.getvalue() and out.getvalue() == ""


def test_n_bound_is_named(tmp_path: Path) -> None:
    """An unbounded --n is refused before any work, with the bound in the message."""
    err = io.StringIO()
    argv = ["generate", "gripper-new", "--n", str(MAX_N + 1), "--out", str(tmp_path / "o")]
    assert main(argv, out=io.StringIO(), err=err) == 2
    assert f"at most {MAX_N}" in err.getvalue() or f"and {MAX_N}" in err.getvalue()
    assert not (tmp_path / "o").exists()


def test_library_bounds_n_and_count(tmp_path: Path) -> None:
    """The library refuses the same sizes (a ConfigError), before creating any folder."""
    from nsplan.domains import get_domain, write_set
    from nsplan.errors import ConfigError

    domain = get_domain("blocksworld-new")
    with pytest.raises(ConfigError, match=f"at most {MAX_N}"):
        domain.generate(10**20)
    with pytest.raises(ConfigError, match="count must be between 1 and"):
        write_set(domain, 3, 10**12, tmp_path / "o")
    assert not (tmp_path / "o").exists()


FULL = [
    ["validate", D, P, PLAN],
    ["validate", D, P, PLAN, "--json"],
    ["generate", "--list"],
    ["--help"],
    ["--version"],
    ["solve", D, P, "--planner", "bfs"],
]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux /dev/full")
@pytest.mark.parametrize(
    "argv", FULL, ids=["validate", "validate-json", "generate-list", "help", "version", "solve"]
)
def test_stdout_on_a_full_disk_is_exit_3(argv: list[str]) -> None:
    """``nsplan ... > /dev/full`` prints one error line on stderr and exits 3, no traceback."""
    path = os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "nsplan", *argv],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONPATH": path},
        )
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr == "nsplan: error: cannot write output: No space left on device\n"
