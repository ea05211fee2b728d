"""h_FF: both explorations of the relaxed graph agree; sub-problems share the task's layout."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.model import Literal, Task, validate
from nsplan.pddl import load_task, parse_task
from nsplan.planners import Budget, Status
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.heuristics import FFHeuristic
from nsplan.planners.search import WeightedAStar
from pipeline_support import generated

DATA = Path(__file__).parent.parent / "data"


def _fixtures() -> dict[str, Task]:
    return {
        "blocksworld-new": generated("blocksworld-new", 5),
        "gripper-new": generated("gripper-new", 5),
        "barman-new": generated("barman-new", 4),
        "briefcase (conditional effects)": load_task(
            DATA / "briefcase" / "domain.pddl", DATA / "briefcase" / "p01.pddl"
        ),
        "rooms (derived predicates)": load_task(
            DATA / "derived" / "rooms" / "domain.pddl", DATA / "derived" / "rooms" / "p01.pddl"
        ),
    }


def _walk(bt: BitsetTask, steps: int, seed: int) -> list[int]:
    """Return the states of a random walk from the init (dead ends included)."""
    rng, state, states = random.Random(seed), bt.init, [bt.init]
    for _ in range(steps):
        successors = bt.successors(state)
        if not successors:
            break
        state = rng.choice(successors)[1]
        states.append(state)
    return states


@pytest.mark.parametrize("name", list(_fixtures()))
def test_parallel_and_counting_explorations_give_the_same_value_and_helpful_actions(
    name: str,
) -> None:
    """Same h and helpful actions on every state of two random walks, for the task's goal."""
    task = _fixtures()[name]
    bt = BitsetTask(task)
    parallel, counting = FFHeuristic(bt, "parallel"), FFHeuristic(bt, "counting")
    states = _walk(bt, 40, 0) + _walk(bt, 40, 1)
    values = [parallel.evaluate(s) for s in states]
    assert values == [counting.evaluate(s) for s in states]
    assert any(0 < h < float("inf") for h, _ in values)  # the walk met informative states


def test_an_unknown_exploration_is_refused() -> None:
    with pytest.raises(ConfigError, match="exploration"):
        FFHeuristic(BitsetTask(generated("gripper-new", 2)), "layered")


def test_a_sub_problem_shares_the_task_layout_and_numbers_new_atoms_after_it() -> None:
    """Masks and heuristic tables are built once; an atom only the sub-goal names is added."""
    task = generated("blocksworld-new", 4)
    bt = BitsetTask(task)
    FFHeuristic(bt)
    plan = WeightedAStar(weight=float("inf")).solve(task, Budget(30)).plan
    assert plan is not None
    state = task.init
    for step in list(plan)[:2]:
        state = task.ground(step.name, step.args).apply(state)
    sub = BitsetTask(task.with_problem(init=state, goal=task.goal[:1]))
    assert sub.pre is bt.pre and sub.derived is bt.derived and sub.ids is bt.ids
    assert sub.decode(sub.init) == state
    odd = Literal(("on", ("b1", "nowhere")))  # no action names it: unknown to the layout
    assert odd.atom not in bt.ids
    unreachable = BitsetTask(task.with_problem(goal=(odd,)))
    assert unreachable.ids[odd.atom] == len(bt.ids) and odd.atom not in bt.ids
    assert FFHeuristic(unreachable)(unreachable.init) == float("inf")
    result = WeightedAStar(weight=float("inf")).solve(task.with_problem(goal=(odd,)), Budget(30))
    assert result.status is Status.UNSOLVABLE


@pytest.mark.parametrize("domain", ["barman-new", "gripper-new", "blocksworld-new"])
def test_a_sub_problem_searched_over_its_task_actions_gets_the_plan_of_its_own_grounding(
    domain: str,
) -> None:
    """From a state part-way along a plan, the shared layout and a fresh parse agree exactly."""
    task = generated(domain, 4)
    search = WeightedAStar(weight=float("inf"))
    plan = search.solve(task, Budget(30)).plan
    assert plan is not None
    state = task.init
    for step in list(plan)[: len(plan) // 2]:
        state = task.ground(step.name, step.args).apply(state)
    BitsetTask(task)  # the task's layout first, as in the pipeline
    shared = task.with_problem(init=state, goal=task.goal[-1:])
    fresh = parse_task(task.domain_pddl, shared.problem_pddl())  # its own grounding
    own, superset = len(BitsetTask(fresh).actions), len(BitsetTask(shared).actions)
    # In Barman-new, actions the mid-plan state cannot reach even ignoring deletes drop out
    # of its own grounding, so there the task's actions are a strict superset.
    assert superset > own if domain == "barman-new" else superset >= own
    a, b = search.solve(shared, Budget(30)), search.solve(fresh, Budget(30))
    assert a.plan is not None and a.plan == b.plan
    assert validate(shared, a.plan).valid
