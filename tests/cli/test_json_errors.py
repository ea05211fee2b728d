"""``--json`` prints one JSON document on stdout for an error too; warnings go to stderr."""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from nsplan.cli import main
from nsplan.cli.output import print_warnings
from nsplan.errors import PDDLSyntaxError
from nsplan.pddl import load_task
from support import DATA, fixture_paths

BROKEN = DATA / "pddl-errors" / "missing-paren.pddl"


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def _argv(command: str, domain: Path) -> list[str]:
    d, p, plan = fixture_paths("blocksworld", "p01")
    return {
        "validate": ["validate", str(domain), str(p), str(plan), "--json"],
        "solve": ["solve", str(domain), str(p), "--planner", "bfs", "--json"],
    }[command]


@pytest.mark.parametrize("command", ["validate", "solve"])
def test_syntax_error_is_a_json_object(command: str) -> None:
    """A PDDL syntax error under --json gives {"error": {type, message, exit_code, file,
    line, column}} on stdout and the human message on stderr."""
    d, p, _ = fixture_paths("blocksworld", "p01")
    with pytest.raises(PDDLSyntaxError) as raised:  # where the reader itself places the error
        load_task(BROKEN, p)
    code, out, err = _run(_argv(command, BROKEN))
    assert code == 2
    error = json.loads(out)["error"]
    assert error["type"] == "PDDLSyntaxError" and error["exit_code"] == 2
    assert error["file"] == str(BROKEN)
    assert (error["line"], error["column"]) == (raised.value.line, raised.value.column)
    assert isinstance(error["line"], int) and isinstance(error["column"], int)
    assert error["message"] in err and err.startswith("nsplan: error: ")


@pytest.mark.parametrize("command", ["validate", "solve"])
def test_missing_file_is_a_json_object(command: str, tmp_path: Path) -> None:
    """A missing file under --json names the file in the JSON error; keys are always there."""
    code, out, _ = _run(_argv(command, tmp_path / "nope.pddl"))
    error = json.loads(out)["error"]
    assert code == 2 and error["file"] == str(tmp_path / "nope.pddl")
    assert {"type", "message", "exit_code", "file", "line", "column"} <= set(error)


def test_llm_config_error_is_a_json_object() -> None:
    """``llm info --json`` with a bad --llm spec gives the JSON error (exit 2)."""
    code, out, _ = _run(["llm", "info", "--llm", "bogus:x", "--json"])
    assert code == 2 and json.loads(out)["error"]["type"] == "LLMConfigError"


def test_usage_error_is_a_json_object() -> None:
    """A usage error under --json is a JSON UsageError; argparse's usage goes to stderr."""
    code, out, err = _run(["validate", "only-one.pddl", "--json"])
    error = json.loads(out)["error"]
    assert code == 2 and error["type"] == "UsageError" and error["exit_code"] == 2
    assert "usage: nsplan validate" in err and "required" in error["message"]


def test_without_json_stdout_stays_empty() -> None:
    """Without --json an error prints nothing on stdout."""
    code, out, err = _run(_argv("validate", BROKEN)[:-1])
    assert code == 2 and out == "" and "syntax error" in err


def test_warnings_printed_once_each_in_order() -> None:
    """Each warning of a task and of its domain is printed once as ``nsplan: warning: ...``."""
    task = SimpleNamespace(
        domain=SimpleNamespace(warnings=("requirement :typing used but not declared",)),
        warnings=("requirement :typing used but not declared", "second"),
    )
    err = io.StringIO()
    assert print_warnings(task, err) == ("requirement :typing used but not declared", "second")
    assert err.getvalue() == (
        "nsplan: warning: requirement :typing used but not declared\nnsplan: warning: second\n"
    )
    assert print_warnings(object(), err) == ()


def test_validate_prints_pddl_warnings(tmp_path: Path) -> None:
    """A domain that uses :typing without declaring it validates with a warning on stderr
    (once the PDDL reader accepts it leniently and records ``warnings``)."""
    from nsplan.model import Task

    names = {f.name for f in dataclasses.fields(Task)} | set(dir(Task))
    if "warnings" not in names:
        pytest.skip("the PDDL reader does not record warnings yet (helper front's change)")
    d, p, plan = fixture_paths("logistics", "p01")
    undeclared = tmp_path / "domain.pddl"
    undeclared.write_text(d.read_text().replace("(:requirements :strips :typing)", ""))
    code, out, err = _run(["validate", str(undeclared), str(p), str(plan), "--json"])
    assert code == 0 and "nsplan: warning: " in err
    assert json.loads(out)["warnings"]
