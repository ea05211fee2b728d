"""Writing problems: parse -> write -> parse gives an equal task, deterministically."""

from __future__ import annotations

from nsplan.model import Literal
from nsplan.pddl import parse_task
from support import fixture_task


def test_roundtrip_is_equal(fixture: tuple[str, str]) -> None:
    """Every fixture survives a write/parse round trip unchanged."""
    task = fixture_task(*fixture)
    again = parse_task(task.domain_pddl, task.problem_pddl())
    assert again == task
    assert again.problem_pddl() == task.problem_pddl()


def test_subproblem_keeps_objects_and_changes_init_and_goal() -> None:
    """A sub-problem has the same objects, the given state as init and the subgoal as goal."""
    task = fixture_task("blocksworld", "p01")
    state = task.ground("unstack", ("c", "a")).apply(task.init)
    sub = task.with_problem(init=state, goal=[Literal(("clear", ("a",)))], name="sub-1")
    text = sub.problem_pddl()
    assert "(problem sub-1)" in text and "(holding c)" in text and "(clear a)" in text
    again = parse_task(task.domain_pddl, text)
    assert again.init == state and again.goal == sub.goal and again.objects == task.objects
