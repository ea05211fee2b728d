"""The one best-first loop: every ordering over bitset states, checked against the model."""

from __future__ import annotations

from collections import deque

import pytest

from nsplan.model import Task, validate
from nsplan.pddl import load_task
from nsplan.planners import (
    BitsetTask,
    Budget,
    FFHeuristic,
    GreedyBestFirstSearch,
    Status,
    WeightedAStar,
)
from nsplan.planners.search import BREADTH_FIRST, GREEDY, Ordering, best_first, weighted
from planners.planner_support import SHARED, SMALL, shared_task

#: Fixtures the masks alone cannot express (conditional effects, formulas, derived
#: predicates), beside mask-exact ones; each with the feature that makes it inexact.
GENERAL = {
    "briefcase": ("briefcase/domain.pddl", "briefcase/p01.pddl", "conditional effects"),
    "formulas": (
        "coverage/formulas-domain.pddl",
        "coverage/formulas-problem.pddl",
        "non-conjunctive preconditions",
    ),
    "when-equality": (
        "coverage/when-equality-domain.pddl",
        "coverage/when-equality-problem.pddl",
        None,  # the grounding decides each (in)equality: no effect stays conditional
    ),
    "derived-blocks": (
        "derived/blocksworld/domain.pddl",
        "derived/blocksworld/p01.pddl",
        "derived predicates",
    ),
    "derived-rooms": ("derived/rooms/domain.pddl", "derived/rooms/p01.pddl", "derived predicates"),
    "costs": ("correctness/costs-domain.pddl", "correctness/costs-problem.pddl", None),
}
ORDERINGS = {"bfs": BREADTH_FIRST, "greedy": GREEDY, "astar": weighted(1.0), "wastar2": weighted(2)}


def _general(name: str) -> Task:
    domain, problem, _ = GENERAL[name]
    return load_task(SHARED / domain, SHARED / problem)


def _reference_length(task: Task) -> int | None:
    """Breadth-first search on the model's own frozenset states: the shortest plan length."""
    succ = task.successor_generator()
    depth = {task.init: 0}
    frontier = deque([task.init])
    if task.is_goal(task.init):
        return 0
    while frontier:
        state = frontier.popleft()
        full = task.derive(state)
        for action in succ.applicable(full):
            child = task.basic(action.apply_unchecked(full))
            if child not in depth:
                depth[child] = depth[state] + 1
                if task.is_goal(child):
                    return depth[child]
                frontier.append(child)
    return None


def _search(task: Task, order: Ordering) -> tuple[Status, int | None, bool]:
    """Run the loop; return the status, plan length and whether the validator accepts it."""
    stats: dict[str, int | float] = {}
    status, plan, _ = best_first(
        BitsetTask(task),
        order,
        deadline=float("inf"),
        clock=lambda: 0.0,
        max_states=None,
        stats=stats,
    )
    if plan is None:
        return status, None, False
    return status, len(plan), validate(task, plan).valid


@pytest.mark.parametrize("name", sorted(GENERAL))
def test_breadth_first_matches_a_frozenset_search(name: str) -> None:
    """On bitset states, with decoded states where the masks cannot judge, breadth-first
    search finds plans exactly as short as a search over the model's own states."""
    task = _general(name)
    status, length, valid = _search(task, BREADTH_FIRST)
    assert status is Status.SOLVED_SATISFICING and valid
    assert length == _reference_length(task)


@pytest.mark.parametrize("order", sorted(ORDERINGS))
@pytest.mark.parametrize("name", sorted(GENERAL) + [f"{d}/{p}" for d, p in SMALL])
def test_every_ordering_finds_valid_plans(name: str, order: str) -> None:
    """Each ordering of the one loop solves every fixture, mask-exact or not, validly."""
    task = _general(name) if name in GENERAL else shared_task(*name.split("/"))
    status, length, valid = _search(task, ORDERINGS[order])
    assert status is Status.SOLVED_SATISFICING and length is not None and valid


@pytest.mark.parametrize("name", sorted(GENERAL))
def test_bitset_task_names_what_its_masks_cannot_express(name: str) -> None:
    """``unsupported`` names the first feature that needs decoded states, None if none."""
    bt = BitsetTask(_general(name))
    reason = GENERAL[name][2]
    assert bt.exact is (reason is None)
    found = bt.unsupported()
    assert (found is None) if reason is None else (found is not None and reason in found)


def test_weighted_with_infinite_weight_is_the_greedy_ordering() -> None:
    """The pipeline's search and ``gbfs`` are one ordering of one loop: the same plans."""
    assert weighted(float("inf")) is GREEDY
    assert not BREADTH_FIRST.informed and GREEDY.informed and weighted(1.5).reopen
    task = shared_task("logistics", "p01.pddl")
    a = WeightedAStar(weight=float("inf")).solve(task, Budget(30.0))
    b = GreedyBestFirstSearch().solve(task, Budget(30.0))
    assert a.plan is not None and a.plan == b.plan


def test_greedy_search_solves_what_the_pipeline_search_refuses() -> None:
    """Outside the masks ``gbfs`` still searches (decoded states); ``WeightedAStar``
    refuses at once, so the pipeline falls back to Fast Downward."""
    task = _general("briefcase")
    assert WeightedAStar(weight=float("inf")).solve(task, Budget(10.0)).status is (
        Status.UNSUPPORTED
    )
    result = GreedyBestFirstSearch().solve(task, Budget(30.0))
    assert result.status is Status.SOLVED_SATISFICING and result.plan is not None
    assert validate(task, result.plan).valid


def test_helpful_actions_have_their_positive_preconditions_true() -> None:
    """FF's helpful actions are first-layer actions of the relaxed plan: each one's
    positive preconditions hold in the state, and a goal state has none."""
    task = shared_task("gripper", "p01.pddl")
    bt = BitsetTask(task)
    h, helpful = FFHeuristic(bt).evaluate(bt.init)
    assert h >= 1 and helpful
    assert all(bt.pre[i] & bt.init == bt.pre[i] for i in helpful)
    goal_state = bt.init | bt.goal_pos
    assert FFHeuristic(bt).evaluate(goal_state) == (0.0, ())


def test_relaxed_closure_reaches_what_deletes_would_hide_and_obeys_the_allowed_actions() -> None:
    """Ignoring deletes, Gripper-new reaches every ball in every room from its start; with
    no action allowed the closure is the state itself (the agenda's and the LLM
    decomposer's one reachability loop)."""
    from nsplan.domains import get_domain
    from nsplan.pddl import parse_task

    dom = get_domain("gripper-new")
    task = parse_task(dom.domain_pddl, dom.generate(3, 0, 0).problem_pddl)
    bt = BitsetTask(task)
    reached = bt.decode(bt.relaxed_closure(bt.init))
    rooms = sorted(o for o, t in task.objects.items() if t == "room")
    balls = sorted(o for o, t in task.objects.items() if t == "ball")
    assert all(("at", (b, r)) in reached for b in balls for r in rooms)
    assert bt.relaxed_closure(bt.init, allowed=()) == bt.init
