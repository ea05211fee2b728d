"""IPC plan files: reading, writing, comments, case, and bad lines."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.errors import PlanFormatError
from nsplan.model import Plan, PlanStep, format_plan, parse_plan, read_plan, write_plan


def test_parse_comments_case_and_blank_lines() -> None:
    """Comments, blank lines and upper case are accepted; names become lower-case."""
    plan = parse_plan("; a comment\n(UNSTACK C A)  ; inline\n\n( put-down   c )\n(noop)\n")
    assert plan.steps == (
        PlanStep("unstack", ("c", "a")),
        PlanStep("put-down", ("c",)),
        PlanStep("noop", ()),
    )


def test_parse_timestamped_form() -> None:
    """VAL's and temporal planners' '0.001: (a x) [1]' lines are accepted."""
    assert parse_plan("0.000: (pick-up a) [1]\n1: (stack a b)\n").steps == (
        PlanStep("pick-up", ("a",)),
        PlanStep("stack", ("a", "b")),
    )


@pytest.mark.parametrize("line", ["pick-up a", "(pick-up a", "(pick-up (a))", "(a) (b)"])
def test_bad_line_is_named_with_its_number(line: str) -> None:
    """A line that is not '(action args)' is an error naming the line number."""
    with pytest.raises(PlanFormatError, match="line 2"):
        parse_plan(f"(ok)\n{line}\n")


def test_format_parse_roundtrip(tmp_path: Path) -> None:
    """Writing and reading a plan file gives the same plan."""
    plan = Plan.of(["(unstack c a)", ("put-down", "c"), PlanStep("pick-up", ("b",))])
    path = tmp_path / "plan.txt"
    write_plan(path, plan)
    assert read_plan(path) == plan
    assert format_plan(plan).endswith("; cost = 3 (unit cost)\n")
    assert not list(tmp_path.glob(".*.tmp"))


def test_unreadable_plan_file_is_named(tmp_path: Path) -> None:
    """A missing plan file is a PlanFormatError naming the path."""
    with pytest.raises(PlanFormatError, match="missing.plan"):
        read_plan(tmp_path / "missing.plan")
