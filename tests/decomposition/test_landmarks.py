"""The landmark decomposer: real landmarks, finer subgoals than the agenda, reached in order."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from nsplan.decomposition import AgendaDecomposer, LandmarkDecomposer
from nsplan.decomposition.landmark_graph import LandmarkFinder
from nsplan.domains import get_domain
from nsplan.errors import ConfigError
from nsplan.model import Literal, Plan, atom
from nsplan.model.validate import validate
from nsplan.pddl import load_task, parse_task
from nsplan.pipeline.methods import make_method, resolve_method
from nsplan.planners import Budget
from nsplan.planners.bitset import BitsetTask, bits
from nsplan.planners.search import GreedyBestFirstSearch
from pipeline_support import generated

DERIVED = Path(__file__).parent.parent / "data" / "derived" / "blocksworld"

#: Blocksworld-new, b1 on the table at p1, b2 at t1; the goal: b1 on b2.
_BW_PROBLEM = """(define (problem two) (:domain blocksworld-new)
  (:objects b1 b2 - block t1 p1 - position)
  (:init (hand-empty) (on-table b1 p1) (on-table b2 t1) (clear b1) (clear b2))
  (:goal (and (on b1 b2))))"""


def _follow(task, subgoals):  # type: ignore[no-untyped-def]
    """Plan each subgoal from the state the previous sub-plan reached; return the joined plan."""
    search = GreedyBestFirstSearch(max_states=50_000)
    state = task.init
    steps = []
    for index, subgoal in enumerate(subgoals):
        result = search.solve(task.with_problem(init=state, goal=subgoal), Budget(20))
        assert result.plan is not None, (index, [str(g) for g in subgoal], result.status)
        for step in result.plan:
            state = task.ground(step.name, step.args).apply(state)
        assert all(lit.holds(state) for lit in subgoal), (index, subgoal)
        steps.extend(result.plan)
    return Plan(tuple(steps))


@pytest.mark.parametrize("depth", [1, 3])
@pytest.mark.parametrize(
    "domain,n", [("blocksworld-new", 5), ("gripper-new", 3), ("barman-new", 3)]
)
def test_subgoals_are_reached_in_order_and_the_joined_plan_validates(
    domain: str, n: int, depth: int
) -> None:
    """Each subgoal is reachable from where the previous one left off; the plan is valid."""
    task = generated(domain, n)
    dec = LandmarkDecomposer(depth=depth).decompose(task, task.init, task.goal, Budget(30))
    assert frozenset(dec.subgoals[-1]) == frozenset(task.goal)
    plan = _follow(task, dec.subgoals)
    assert validate(task, plan).valid


@pytest.mark.parametrize(
    "domain,depth,predicates",
    [
        ("barman-new", 1, {"shaked", "contains"}),
        ("barman-new", 3, {"shaked", "unshaked", "contains", "holding"}),
        ("gripper-new", 1, {"carry"}),
    ],
)
def test_subgoals_are_finer_than_the_agendas(domain: str, depth: int, predicates: set[str]) -> None:
    """Barman-new gets shaker (and at depth 3 shot) states, Gripper-new carries."""
    task = generated(domain, 3)
    agenda = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(30))
    dec = LandmarkDecomposer(depth=depth).decompose(task, task.init, task.goal, Budget(30))
    assert len(dec.subgoals) > len(agenda.subgoals)
    goal = set(task.goal)
    steps = {lit.atom[0] for sg in dec.subgoals for lit in sg if lit not in goal}
    assert predicates <= steps, steps
    for sg in agenda.subgoals:  # the agenda's subgoals are all still there, in order
        assert tuple(sg) in dec.subgoals
    record = dec.to_record()
    json.dumps(record)
    assert record["decomposer"] == "landmarks" and record["landmark_depth"] == depth
    assert record["orderings"] >= 0 and record["time_s"] >= 0
    if domain == "barman-new":
        assert record["landmarks"] > 0  # the shaker's states are fact landmarks
    else:
        assert record["disjunctive_choices"] > 0  # "some gripper carries the ball"


def test_blocksworld_landmarks_are_real() -> None:
    """To put b1 on b2 the hand must hold b1: a landmark the check confirms, ordered first."""
    dom = get_domain("blocksworld-new")
    task = parse_task(dom.domain_pddl, _BW_PROBLEM)
    bt = BitsetTask(task)
    finder = LandmarkFinder(bt, bt.init, ["b1", "b2"])
    on, holding = bt.ids[atom("on", "b1", "b2")], bt.ids[atom("holding", "b1")]
    step = finder.step(on)
    assert [bt.atoms[b] for b in bits(step.facts)] == [atom("holding", "b1")]
    assert finder.is_landmark(holding, on)
    assert not finder.is_landmark(bt.ids[atom("holding", "b2")], on)
    dec = LandmarkDecomposer().decompose(task, task.init, task.goal, Budget(10))
    assert dec.subgoals == ((Literal(atom("holding", "b1")),), task.goal)
    assert dec.record["landmarks"] == 1 and dec.record["orderings"] == 1


def test_method_solves_barman_and_the_trace_shows_the_landmarks() -> None:
    """``symbolic:decomposer=landmarks`` asks no model, solves Barman-new n = 3, traces it."""
    assert resolve_method("symbolic:decomposer=landmarks").uses_model is False
    assert resolve_method("symbolic:decomposer=landmarks,landmark-depth=3").uses_model is False
    task = generated("barman-new", 3)
    result = make_method("symbolic:decomposer=landmarks").solve(task, Budget(60))
    assert result.plan is not None and validate(task, result.plan).valid
    top = result.details["trace"]["decompositions"][0]
    assert top["decomposer"] == "landmarks" and top["landmarks"] > 0
    assert top["depth"] == 0 and top["landmark_depth"] == 1  # the trace's depth is kept
    assert len(top["subgoals"]) > len(top["agenda"]["subgoals"])


def test_unsupported_task_falls_back_to_the_agenda() -> None:
    """Derived predicates: the agenda's decomposition, and the record says why."""
    task = load_task(DERIVED / "domain.pddl", DERIVED / "p01.pddl")
    dec = LandmarkDecomposer().decompose(task, task.init, task.goal, Budget(10))
    agenda = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(10))
    assert dec.record["fallback"] == "agenda"
    assert dec.record["reason"] == "derived predicates"
    assert dec.subgoals == agenda.subgoals


def test_bad_settings_are_refused() -> None:
    """A depth or a cap below one is a configuration error, not a silent no-op."""
    with pytest.raises(ConfigError):
        LandmarkDecomposer(depth=0)
    with pytest.raises(ConfigError):
        LandmarkDecomposer(max_states=0)


def test_cli_plans_with_the_landmark_decomposer(capsys: pytest.CaptureFixture[str]) -> None:
    """``nsplan plan --decomposer landmarks`` plans with no model and prints a valid plan."""
    from nsplan.cli import main

    argv = ["plan", "tests/data/blocksworld/domain.pddl", "tests/data/blocksworld/p01.pddl"]
    assert main([*argv, "--method", "symbolic", "--decomposer", "landmarks"]) == 0
    assert "valid plan" in capsys.readouterr().out


def test_steps_inside_one_agenda_group_are_checked_against_the_literals_before_them() -> None:
    """IPC probBLOCKS-17-0: the agenda gives one group of goal literals; no step may hold a
    block that a kept literal of the same group has another block standing on.

    Before the fix the steps of every literal of a group were found from the group's first
    state, so ``(holding j)`` was asked together with ``(on d j)``: an unreachable subgoal
    the relaxation cannot refute, and the run timed out on it after 36 s. Now each literal's
    steps come from a dry run to the literals before it.
    """
    ipc = Path(__file__).parent.parent / "data" / "ipc" / "blocksworld"
    task = load_task(ipc / "domain.pddl", ipc / "probBLOCKS-17-0.pddl")
    dec = LandmarkDecomposer().decompose(task, task.init, task.goal, Budget(30))
    for subgoal in dec.subgoals:
        held = {lit.atom[1][0] for lit in subgoal if lit.atom[0] == "holding"}
        under = {lit.atom[1][1] for lit in subgoal if lit.atom[0] == "on" and lit.positive}
        assert not held & under, [str(g) for g in subgoal]
    result = make_method("symbolic:decomposer=landmarks").solve(task, Budget(60))
    assert result.plan is not None and validate(task, result.plan).valid, result.message


def test_a_ball_is_picked_up_before_its_robot_moves_to_the_drop_room() -> None:
    """Of a drop's two facts, the pick comes first: from the drop room it would need the robot
    to leave again. Before, the cheaper-first tie-break sent robot1 to room3 first."""
    dom = get_domain("gripper-new")
    task = parse_task(dom.domain_pddl, dom.generate(2, 0, 0).problem_pddl)
    assert str(task.goal[0]) == "(at ball1 room3)" and Literal(atom("at", "ball1", "room4")).holds(
        task.init
    )
    decomposition = LandmarkDecomposer().decompose(task, task.init, task.goal, Budget(30))
    subgoals = [{str(g) for g in sg} for sg in decomposition.subgoals]
    carry = next(i for i, sg in enumerate(subgoals) if "(carry left1 ball1)" in sg)
    moved = next(i for i, sg in enumerate(subgoals) if "(at-robot robot1 room3)" in sg)
    assert carry < moved
    _follow(task, decomposition.subgoals)
