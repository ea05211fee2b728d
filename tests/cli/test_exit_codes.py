"""Exit codes are defined once (nsplan.cli.exit_codes) and listed in --help."""

from __future__ import annotations

import ast
import contextlib
import io
from pathlib import Path

import pytest

from nsplan.cli import main
from nsplan.cli.exit_codes import ExitCode

CLI = Path(__file__).resolve().parents[2] / "src" / "nsplan" / "cli"

#: Command modules that still return literal codes (none: keep it that way).
PENDING: set[str] = set()


def _help(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):  # argparse prints help on sys.stdout
        assert main(argv) == 0
    return out.getvalue()


@pytest.mark.parametrize("argv", [["--help"], ["validate", "--help"], ["generate", "--help"]])
def test_help_lists_every_exit_code(argv: list[str]) -> None:
    """The help's epilog names every exit code with its meaning."""
    text = " ".join(_help(argv).split())
    assert "exit codes:" in text
    for code in ExitCode:
        assert f"{code.value} {code.describe()}" in text, code


def test_cli_modules_return_no_literal_exit_code() -> None:
    """No command module returns a bare integer: each imports ExitCode instead."""
    offenders = []
    for path in sorted(CLI.glob("*.py")):
        if path.name in PENDING:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Return) and isinstance(node.value, ast.Constant):
                if isinstance(node.value.value, int) and not isinstance(node.value.value, bool):
                    offenders.append(f"{path.name}:{node.lineno}")
            if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
                if any(n.startswith(("EXIT_", "_EXIT_")) for n in names):
                    offenders.append(f"{path.name}:{node.lineno}")
    assert not offenders, offenders


def test_exit_codes_are_the_documented_numbers() -> None:
    """The numbers are a contract with scripts: 0 ok, 1 no, 2 bad input, 3 failure, 130."""
    assert [int(c) for c in ExitCode] == [0, 1, 2, 3, 130]
    out, err = io.StringIO(), io.StringIO()
    assert main(["validate", "/nonexistent/d.pddl", "p", "q"], out=out, err=err) == 2
