"""Limits and output paths that used to escape as tracebacks: each is a clear error or honoured.

`--time-limit 1e10` and `inf` raised OverflowError; `-o` into a folder, a missing folder or
a read-only folder failed only after the plan was found; `--memory-limit 99999999999999`
crashed Fast Downward's driver and `--memory-limit 1` read "unexpected exit code 127";
`--time-limit 0.001` still solved.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from pathlib import Path

import pytest

from nsplan.cli.main import main
from nsplan.errors import ConfigError
from nsplan.planners import Budget, FastDownward, Status
from nsplan.planners.base import MAX_MEMORY_MB, MAX_TIME_S
from planners.planner_support import SHARED, fake_environ, shared_task

DOMAIN = SHARED / "blocksworld" / "domain.pddl"
PROBLEM = SHARED / "blocksworld" / "p01.pddl"


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(["solve", str(DOMAIN), str(PROBLEM), *argv], out, err)
    return code, out.getvalue(), err.getvalue()


def test_budget_infinite_time_is_no_limit_and_huge_limits_are_errors() -> None:
    """inf means no limit; limits no clock or OS can hold are ConfigErrors, not overflows."""
    assert Budget(time_s=math.inf).time_s is None
    assert Budget(time_s=MAX_TIME_S).time_s == MAX_TIME_S
    for bad in (1e10, math.nan, -math.inf):
        with pytest.raises(ConfigError):
            Budget(time_s=bad)
    assert Budget(memory_mb=MAX_MEMORY_MB).memory_mb == MAX_MEMORY_MB
    with pytest.raises(ConfigError, match="too large"):
        Budget(memory_mb=99999999999999)


def test_cli_time_limits(fd_driver: Path) -> None:
    """1e10 is bad input (exit 2, no traceback); inf solves; 0.001 s is honoured: timeout."""
    code, _, err = run("--time-limit", "1e10")
    assert code == 2 and "too large" in err and "Traceback" not in err
    code, out, _ = run("--time-limit", "inf")
    assert code == 0 and "status: solved" in out
    code, out, _ = run("--time-limit", "0.001")
    assert code == 1 and "status: timeout" in out


def test_cli_memory_limits(fd_driver: Path) -> None:
    """A limit too large for the OS or too small for Fast Downward is bad input that says so."""
    code, _, err = run("--memory-limit", "99999999999999")
    assert code == 2 and "memory limit" in err and "too large" in err
    code, _, err = run("--memory-limit", "1")
    assert code == 2 and "memory limit too small" in err


def test_memory_error_under_a_limit_is_out_of_memory(fake_driver: Path, workdir_root: Path) -> None:
    """A component that dies of MemoryError under a memory limit is out of memory, with a
    message naming the limit, not a planner crash."""
    env = fake_environ(fake_driver.parent, exit=30, stderr="MemoryError\n")
    fd = FastDownward(driver=fake_driver, workdir_root=workdir_root, environ=env)
    result = fd.solve(shared_task("blocksworld", "p01.pddl"), Budget(10.0, memory_mb=64))
    assert result.status is Status.OUT_OF_MEMORY
    assert "memory limit too small" in result.message and "64 MB" in result.message


def _read_only_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    for candidate in (folder, Path("/sys")):
        try:
            fd, probe = tempfile.mkstemp(dir=candidate)
        except OSError:
            return candidate
        os.close(fd)
        os.unlink(probe)
    pytest.skip("no folder here refuses new files (running as root without a read-only /sys)")


@pytest.mark.parametrize("where", ["folder", "missing", "read-only", "file-as-folder"])
def test_bad_output_path_is_refused_before_planning(
    fake_driver: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str
) -> None:
    """-o into a folder, a missing or read-only folder: exit 2 before the planner starts,
    and no temporary plan file is left."""
    argv_out = tmp_path / "argv.json"
    monkeypatch.setenv("FAST_DOWNWARD", str(fake_driver))
    monkeypatch.setenv(
        "FAKE_FD_SPEC", fake_environ(fake_driver.parent, argv_out=str(argv_out))["FAKE_FD_SPEC"]
    )
    (tmp_path / "afile").write_text("")
    target = {
        "folder": tmp_path,
        "missing": tmp_path / "nowhere" / "p.plan",
        "read-only": _read_only_folder(tmp_path) / "p.plan",
        "file-as-folder": tmp_path / "afile" / "p.plan",
    }[where]
    before = set(target.parent.iterdir()) if target.parent.is_dir() else set()
    code, _, err = run("-o", str(target))
    assert code == 2 and str(target) in err and "Traceback" not in err
    assert not argv_out.exists(), "the planner ran although the output path was unusable"
    after = set(target.parent.iterdir()) if target.parent.is_dir() else set()
    assert after == before


def test_plan_that_cannot_be_written_is_printed_not_lost(
    fake_driver: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """If the -o folder disappears while the planner runs, the plan is printed, the error
    names the file, the exit code is 3, and no temporary plan file is left."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    plan = "(unstack c a)\n(put-down c)\n; cost = 2 (unit cost)\n"
    spec = fake_environ(fake_driver.parent, plans={"sas_plan": plan})
    monkeypatch.setenv("FAKE_FD_SPEC", spec["FAKE_FD_SPEC"])
    # A driver that also removes the output folder, as a user or a clean-up job might.
    real = fake_driver.read_text()
    fake_driver.write_text(f"import shutil\nshutil.rmtree({str(out_dir)!r})\n" + real)
    target = out_dir / "p.plan"
    code, out, err = run("-o", str(target), "--fast-downward", str(fake_driver))
    assert code == 3
    assert "(unstack c a)" in out and "(put-down c)" in out
    assert f"cannot write the plan to {target}" in err and "Traceback" not in err
    assert not out_dir.exists()
