"""The goal-agenda decomposer on the benchmark domains and their classic IPC forms."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.decomposition import AgendaDecomposer
from nsplan.model import Literal
from nsplan.pddl import load_task
from nsplan.planners import Budget
from pipeline_support import generated

IPC = Path(__file__).parent.parent / "data" / "ipc"


def _check_shape(task, dec) -> None:  # type: ignore[no-untyped-def]
    assert frozenset(dec.subgoals[-1]) == frozenset(task.goal)
    for earlier, later in zip(dec.subgoals, dec.subgoals[1:], strict=False):
        assert set(earlier) <= set(later), "subgoals are cumulative"


@pytest.mark.parametrize("domain", ["blocksworld-new", "gripper-new", "barman-new"])
def test_agenda_ends_with_goal_and_is_cumulative(domain: str) -> None:
    """On every benchmark domain the agenda's subgoals grow and end with the goal."""
    task = generated(domain, 5)
    dec = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(30))
    _check_shape(task, dec)
    assert len(dec.subgoals) > 1
    assert dec.to_record()["decomposer"] == "agenda"


def test_blocksworld_stacks_are_built_bottom_up() -> None:
    """A block's goal comes after the goal of the block it is to stand on."""
    task = generated("blocksworld-new", 6)
    dec = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(30))
    first_seen: dict[Literal, int] = {}
    for i, sg in enumerate(dec.subgoals):
        for lit in sg:
            first_seen.setdefault(lit, i)
    for lit in task.goal:
        if lit.atom[0] == "on" and not lit.holds(task.init):
            below = lit.atom[1][1]
            support = [g for g in task.goal if g.atom[1] and g.atom[1][0] == below]
            for s in support:
                if not s.holds(task.init):
                    assert first_seen[s] <= first_seen[lit], (s, lit)


def test_gripper_parking_goals_come_last() -> None:
    """Robot parking goals, which deliveries destroy, are ordered after the ball goals."""
    task = generated("gripper-new", 6)
    dec = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(30))
    order = [lit for g in dec.record["order"] for lit in g]
    kinds = [text.startswith("(at-robot") for text in order]
    assert kinds == sorted(kinds), order


@pytest.mark.parametrize(
    "folder,problem",
    [
        ("blocksworld", "probBLOCKS-5-0.pddl"),
        ("gripper", "prob01.pddl"),
        ("barman", "pfile01-001.pddl"),
    ],
)
def test_agenda_on_classic_ipc_forms(folder: str, problem: str) -> None:
    """The agenda needs no domain knowledge: it works on the IPC domains as they are."""
    task = load_task(IPC / folder / "domain.pddl", IPC / folder / problem)
    dec = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(30))
    _check_shape(task, dec)


def test_single_unmet_literal_is_not_split() -> None:
    """With one unmet literal there is nothing to order: the goal is the only subgoal."""
    task = generated("blocksworld-new", 4)
    goal = (task.goal[0],)
    dec = AgendaDecomposer().decompose(task, task.init, goal, Budget(5))
    assert dec.subgoals == (goal,)
