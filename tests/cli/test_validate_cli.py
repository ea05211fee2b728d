"""``nsplan validate`` through ``main(argv)``: output, JSON, exit codes, no tracebacks."""

from __future__ import annotations

import io
import json
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan import __version__
from nsplan.cli import main
from support import fixture_paths


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_valid_plan_exit_0() -> None:
    """A valid plan prints its verdict and exits 0."""
    d, p, plan = fixture_paths("gripper", "p01")
    code, out, _ = _run("validate", str(d), str(p), str(plan))
    assert code == 0 and "plan valid: 11 steps" in out


def test_invalid_plan_exit_1_with_json(tmp_path: Path) -> None:
    """An invalid plan exits 1; --json gives the failing step and false preconditions."""
    d, p, _ = fixture_paths("blocksworld", "p01")
    bad = tmp_path / "bad.plan"
    bad.write_text("(pick-up a)\n")
    code, out, _ = _run("validate", str(d), str(p), str(bad), "--json")
    data = json.loads(out)
    assert code == 1 and data["valid"] is False
    assert data["nsplan"]["failure"]["false_preconditions"] == ["(clear a)"]


@pytest.mark.parametrize("broken", ["domain", "problem", "plan"])
def test_unusable_input_exit_2(tmp_path: Path, broken: str) -> None:
    """A syntax error or missing file in any input exits 2 with a one-line error."""
    paths = dict(zip(["domain", "problem", "plan"], fixture_paths("blocksworld", "p01")))
    bad = tmp_path / f"bad-{broken}"
    bad.write_text("(define (domain" if broken != "plan" else "pick-up a\n")
    paths[broken] = bad
    code, out, err = _run("validate", *(str(paths[k]) for k in ("domain", "problem", "plan")))
    assert code == 2
    assert err.startswith("nsplan: error: ") and str(bad) in err
    assert "Traceback" not in err


def test_missing_file_exit_2(tmp_path: Path) -> None:
    """A file that does not exist exits 2 naming the file."""
    d, p, plan = fixture_paths("blocksworld", "p01")
    code, _, err = _run("validate", str(d), str(tmp_path / "x.pddl"), str(plan))
    assert code == 2 and "x.pddl: file not found" in err


def test_val_option_reports_both_verdicts(tmp_path: Path) -> None:
    """--val PATH runs VAL too; a VAL rejection makes the overall verdict invalid."""
    script = tmp_path / "Validate"
    script.write_text("#!/bin/sh\necho 'Plan invalid'\nexit 1\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    d, p, plan = fixture_paths("blocksworld", "p01")
    code, out, err = _run("validate", str(d), str(p), str(plan), "--val", str(script), "--json")
    data = json.loads(out)
    assert data["nsplan"]["valid"] is True and data["val"]["valid"] is False
    assert data["agree"] is False and code == 1


def test_version_and_help() -> None:
    """--version prints the version; --help shows examples."""
    proc = subprocess.run(
        [sys.executable, "-m", "nsplan", "--version"], capture_output=True, text=True, check=True
    )
    assert proc.stdout.strip() == f"nsplan {__version__}"
    proc = subprocess.run(
        [sys.executable, "-m", "nsplan", "validate", "--help"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and "examples:" in proc.stdout


class _ClosedPipe(io.StringIO):
    def write(self, s: str) -> int:
        raise BrokenPipeError


def test_broken_pipe_is_not_a_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    """When the reader of our output goes away (`| head`), main returns quietly."""
    import importlib

    monkeypatch.setattr(importlib.import_module("nsplan.cli.main"), "_silence_stdout", lambda: None)
    d, p, plan = fixture_paths("gripper", "p01")
    err = io.StringIO()
    assert main(["validate", str(d), str(p), str(plan)], out=_ClosedPipe(), err=err) == 0
    assert err.getvalue() == ""
