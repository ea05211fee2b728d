"""The VAL adapter: a plan counts as valid only if VAL exits 0 AND prints 'Plan valid'.

VAL itself is not installable here (no package ships it), so the verdict logic is tested
with small executable scripts that behave like VAL's known outputs; a real VAL run happens
when a ``Validate`` binary is on PATH or named by $VAL.
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from nsplan.errors import ValidatorError
from nsplan.model.val import find_val, run_val
from support import fixture_paths


def _script(tmp_path: Path, body: str) -> str:
    path = tmp_path / "Validate"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def _texts() -> tuple[str, str, str]:
    return tuple(p.read_text() for p in fixture_paths("blocksworld", "p01"))  # type: ignore[return-value]


@pytest.mark.parametrize(
    ("body", "valid"),
    [
        (
            "echo 'Checking plan: plan.txt'; echo 'Plan executed successfully - checking goal'; "
            "echo 'Plan valid'; echo 'Final value: 8'; exit 0",
            True,
        ),
        ("echo 'Plan failed to execute'; echo 'Plan invalid'; exit 1", False),
        # VAL exits 0 on some unreadable inputs without a verdict line: not valid.
        ("echo 'Bad plan description!'; exit 0", False),
        ("echo 'Plan valid'; exit 2", False),
    ],
)
def test_verdict_needs_exit_zero_and_plan_valid_line(
    tmp_path: Path, body: str, valid: bool
) -> None:
    """Only exit code 0 together with a 'Plan valid' line is a valid verdict."""
    binary = _script(tmp_path, body)
    verdict = run_val(binary, *_texts())
    assert verdict.valid is valid


def test_find_val_order(tmp_path: Path) -> None:
    """An explicit path wins over $VAL, which wins over PATH; a missing one is an error."""
    binary = _script(tmp_path, "exit 0")
    assert find_val(binary, environ={"PATH": ""}) == binary
    assert find_val(None, environ={"VAL": binary, "PATH": ""}) == binary
    assert find_val(None, environ={"PATH": str(tmp_path)}) == binary
    with pytest.raises(ValidatorError, match="not found"):
        find_val(None, environ={"PATH": str(tmp_path / "empty")})
    with pytest.raises(ValidatorError, match="not found"):
        find_val(str(tmp_path / "nope"), environ={"PATH": ""})


@pytest.mark.skipif(
    not (os.environ.get("VAL") or shutil.which("Validate")),
    reason="VAL (Validate) is not installed on this machine",
)
def test_real_val_agrees_on_fixture() -> None:
    """With a real VAL, the fixture's plan is valid for VAL too."""
    verdict = run_val(find_val(), *_texts())
    assert verdict.valid, verdict.output_tail
