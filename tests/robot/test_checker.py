"""The whitelist check: only straight-line primitive calls on known objects that replay a plan."""

from __future__ import annotations

import pytest

from nsplan.errors import InputError, RobotProgramError
from nsplan.model import Plan
from nsplan.robot import check_program, primitives_for
from robot.robot_support import benchmark

TASK, _ = benchmark("blocksworld-new")
PLAN = Plan.of(["(unstack b1 b2)", "(put-down b1 p1)"])
PRIMS = primitives_for(TASK)
GOOD = 'pick("b1")\nplace("b1", "p1")\n'


def check(source: str) -> object:
    return check_program(source, TASK, PLAN, primitives=PRIMS)


def test_a_good_program_is_accepted_with_its_calls_and_lines() -> None:
    """String literals, bare object names, keywords, docstrings, comments and pass are fine."""
    source = '"""Doc."""\n# comment\npick(b1)\npass\nplace(block="b1", target=p1)\n'
    program = check_program(source, TASK, PLAN, primitives=PRIMS)
    assert program.calls == (("pick", ("b1",)), ("place", ("b1", "p1")))
    assert program.lines == (3, 5)


@pytest.mark.parametrize(
    ("source", "line", "message"),
    [
        ('import os\npick("b1")\nplace("b1", "p1")\n', 1, "imports are not allowed"),
        ('pick("b1")\nfrom os import system\n', 2, "imports are not allowed"),
        ('pick("b1")\nos.system("rm -rf /")\n', 2, r"attribute access \(os.system\)"),
        ('pick("b1")\nplace("b1".upper(), "p1")\n', 2, "attribute access"),
        ('exec("pick(1)")\n', 1, r"call of exec\(\) is not allowed"),
        ('pick("b1")\neval("1")\n', 2, r"call of eval\(\)"),
        ('pick("b1")\nfly("b1")\n', 2, "unknown primitive 'fly'"),
        ('pick("b9")\n', 1, "unknown object 'b9'"),
        ('pick("b1")\nplace("b1", "moon")\n', 2, "unknown object 'moon'"),
        ('pick("b1")\nplace("b1", 3)\n', 2, "not an object name"),
        ('pick("b1")\nplace("b1")\n', 2, "needs exactly the arguments"),
        ('pick("b1", how="gently")\n', 1, "has no parameter 'how'"),
        ('for b in ["b1"]:\n    pick(b)\n', 1, "For statements are not allowed"),
        ("def f():\n    pass\n", 1, "FunctionDef statements are not allowed"),
        ('x = "b1"\n', 1, "Assign statements are not allowed"),
        ('place("b1", "p1")\npick("b1")\n', 1, r"does not replay plan step 1 \(unstack b1 b2\)"),
        ('pick("b2")\nplace("b2", "p1")\n', 1, r"expected pick\(b1\)"),
        ('pick("b1")\n', 1, r"plan step 2 \(put-down b1 p1\).*is missing"),
        (GOOD + 'pick("b1")\n', 3, "beyond the plan's 2 step"),
        ('pick("b1"\n', 1, "not valid Python"),
        ('pick(*["b1"])\n', 1, r"\*args are not allowed"),
        ("1 + 1\n", 1, "only primitive calls"),
    ],
)
def test_unsafe_or_wrong_programs_are_rejected_with_the_line(
    source: str, line: int, message: str
) -> None:
    """Each rejection is a RobotProgramError naming the offending line and what is wrong."""
    with pytest.raises(RobotProgramError, match=message) as info:
        check(source)
    assert info.value.line == line
    assert isinstance(info.value, InputError) and isinstance(info.value, ValueError)
    assert str(info.value).startswith(f"line {line}: ")


def test_an_empty_program_is_rejected_without_a_line() -> None:
    """A program with no calls misses the first step; there is no line to blame."""
    with pytest.raises(RobotProgramError, match="stops after 0 call") as info:
        check("")
    assert info.value.line is None


def test_the_checker_never_executes_the_program(tmp_path: object) -> None:
    """Checking code that would have side effects has none: nothing is executed."""
    import pathlib

    marker = pathlib.Path(str(tmp_path)) / "touched"
    source = f'open("{marker}", "w")\n'
    with pytest.raises(RobotProgramError):
        check(source)
    assert not marker.exists()
