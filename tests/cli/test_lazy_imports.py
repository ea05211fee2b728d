"""Start-up: a command imports its own modules only, and ``import nsplan`` loads no layer.

Each check runs in a fresh interpreter, because this test process has long since imported
everything. The whole-process figures are measured by benchmarks/bench_startup.py, not here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from support import fixture_paths

SRC = Path(__file__).resolve().parents[2] / "src"

#: Modules of the other commands and of the layers only they use.
FOREIGN = {
    "validate": ("nsplan.cli.solve_cmd", "nsplan.cli.generate_cmd", "nsplan.cli.llm_cmd",
                 "nsplan.planners", "nsplan.llm", "nsplan.domains"),
    "generate": ("nsplan.cli.solve_cmd", "nsplan.cli.validate_cmd", "nsplan.cli.llm_cmd",
                 "nsplan.planners", "nsplan.llm"),
    "llm": ("nsplan.cli.solve_cmd", "nsplan.cli.validate_cmd", "nsplan.cli.generate_cmd",
            "nsplan.planners", "nsplan.pddl", "nsplan.domains", "nsplan.model"),
}  # fmt: skip


def _modules_after(code: str) -> set[str]:
    """Run ``code`` in a fresh interpreter and return the names in its sys.modules."""
    script = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    path = os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    )
    return set(json.loads(proc.stdout.splitlines()[-1]))


def test_import_nsplan_loads_no_layer() -> None:
    """``import nsplan`` loads neither the model, the PDDL reader nor lark."""
    loaded = _modules_after("import nsplan")
    assert not loaded & {"nsplan.model", "nsplan.pddl", "nsplan.errors", "lark", "pddl"}


def test_public_names_still_import() -> None:
    """``from nsplan import load_task`` and ``import *`` give the real objects."""
    loaded = _modules_after(
        "from nsplan import *\nfrom nsplan import load_task\n"
        "import nsplan.pddl\nassert load_task is nsplan.pddl.load_task\n"
        "assert validate.__module__ == 'nsplan.model.validate'"
    )
    assert "nsplan.model" in loaded


def test_unknown_attribute_is_attribute_error() -> None:
    """A name nsplan does not export raises AttributeError, as for any module."""
    import nsplan

    with pytest.raises(AttributeError, match="no_such_name"):
        nsplan.no_such_name  # noqa: B018


@pytest.mark.parametrize("command", sorted(FOREIGN))
def test_command_imports_only_its_own_modules(command: str) -> None:
    """Running one command imports none of the other commands' modules."""
    d, p, plan = fixture_paths("blocksworld", "p01")
    argv = {
        "validate": ["validate", str(d), str(p), str(plan)],
        "generate": ["generate", "--list"],
        "llm": ["llm", "--help"],
    }[command]
    loaded = _modules_after(
        "import contextlib, io\nfrom nsplan.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n    main({argv!r})"
    )
    assert f"nsplan.cli.{command}_cmd" in loaded
    leaked = sorted(m for m in loaded for f in FOREIGN[command] if m == f or m.startswith(f + "."))
    assert not leaked, leaked


def test_help_lists_every_command() -> None:
    """``nsplan --help`` and ``nsplan -h validate`` still list every registered command."""
    import contextlib
    import io

    from nsplan.cli import main
    from nsplan.cli.main import COMMANDS

    for argv in (["--help"], ["-h", "validate"]):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(argv) == 0
        assert all(name in out.getvalue() for name in COMMANDS), argv
