"""MCTS on hand-built fixed trees: goal paths, early failure, determinism, rollout, UCB1."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nsplan.mcts import (
    SearchOutcome,
    StateTree,
    TreeEdge,
    TreeNode,
    mcts_search,
    rollout,
    ucb1,
)
from nsplan.model import GroundAction

EMPTY: frozenset[tuple[str, tuple[str, ...]]] = frozenset()


def make_tree(spec: list[tuple[int, float, bool]], root_goal: bool = False) -> StateTree:
    """Build a tree from (parent, weight, is_goal) for nodes 1..n (parents come first)."""
    children: dict[int, list[int]] = {0: []}
    depth = {0: 0}
    for i, (parent, _, _) in enumerate(spec, start=1):
        children.setdefault(parent, []).append(i)
        children[i] = []
        depth[i] = depth[parent] + 1
    nodes = [TreeNode(0, frozenset({("n", ("0",))}), None, 0, root_goal, tuple(children[0]))]
    edges = []
    for i, (parent, weight, goal) in enumerate(spec, start=1):
        state = frozenset({("n", (str(i),))})
        nodes.append(TreeNode(i, state, parent, depth[i], goal, tuple(children[i])))
        action = GroundAction("a", (str(i),), EMPTY, EMPTY, EMPTY, EMPTY)
        edges.append(TreeEdge(parent, i, action, weight, 1, (0,)))
    return StateTree(tuple(nodes), tuple(edges), (), len(edges))


def assert_goal_path(tree: StateTree, path: tuple[int, ...]) -> None:
    """``path`` starts at the root, follows tree edges, and ends at its first goal node."""
    assert path and path[0] == 0
    edges = {(e.parent, e.child) for e in tree.edges}
    for parent, child in zip(path, path[1:]):
        assert (parent, child) in edges and child in tree.nodes[parent].children
    assert tree.nodes[path[-1]].is_goal
    # The search stops as soon as it selects a goal, so it never walks through one.
    assert not any(tree.nodes[v].is_goal for v in path[:-1])


def test_returns_a_goal_path_when_one_exists() -> None:
    """The search returns the path root..goal, and the goal satisfies the subgoal."""
    tree = make_tree(
        [(0, -1, False), (0, -2, False), (1, -1, False), (3, -1, True), (2, -1, False)]
    )
    result = mcts_search(tree, random.Random(0))
    assert result.outcome is SearchOutcome.GOAL and result.found
    assert result.path == (0, 1, 3, 4)
    assert_goal_path(tree, result.path)


def test_fails_at_once_when_no_node_is_a_goal() -> None:
    """No goal node: failure without a single iteration."""
    tree = make_tree([(0, -1, False), (1, -1, False), (0, -3, False)])
    result = mcts_search(tree, random.Random(0), iterations=10**6)
    assert result.outcome is SearchOutcome.NO_GOAL_IN_TREE
    assert result.iterations == 0 and not result.found and result.path == ()
    assert result.visits == (0, 0, 0, 0)


def test_root_goal_gives_the_empty_path() -> None:
    """A subgoal that holds at the root is solved by the empty plan, no iteration."""
    result = mcts_search(make_tree([(0, -1, False)], root_goal=True), random.Random(0))
    assert result.outcome is SearchOutcome.ROOT_IS_GOAL and result.path == (0,)


def test_deterministic_for_a_seed() -> None:
    """The same seed gives the same path, iteration count and statistics."""
    spec = [(0, -1, False)] * 6 + [(k, -1.0, k == 5) for k in range(1, 7)]
    tree = make_tree(spec)
    runs = [mcts_search(tree, random.Random(7)) for _ in range(3)]
    assert len({(r.path, r.iterations, r.visits, r.values) for r in runs}) == 1
    # Five dead-end leaves and one goal under the root: the draw of s_r decides how soon.
    lottery = make_tree([(0, -1.0, k == 3) for k in range(6)])
    others = {mcts_search(lottery, random.Random(s)).iterations for s in range(20)}
    assert len(others) > 1  # the seed matters: s_r is drawn at random


def test_rollout_prefers_the_high_weight_branch() -> None:
    """Simulation follows the highest action weight: the goal behind it rewards 1/(1+d)."""
    # root -> 1; 1 -> 2 (w -0.1, leads to goal leaf 4), 1 -> 3 (w -5, non-goal leaf)
    tree = make_tree([(0, -1, False), (1, -0.1, False), (1, -5.0, False), (2, -1, True)])
    assert rollout(tree, 1) == (4, pytest.approx(1 / 3))
    flipped = make_tree([(0, -1, False), (1, -5.0, False), (1, -0.1, False), (2, -1, True)])
    assert rollout(flipped, 1) == (3, 0.0)


def test_reward_is_exactly_one_over_one_plus_d() -> None:
    """Reward 1/(1+d) for a goal leaf d steps below s_r; 1 when s_r is a goal; 0 otherwise."""
    chain = make_tree([(0, -1, False), (1, -1, False), (2, -1, False), (3, -1, True)])
    assert rollout(chain, 1) == (4, 1 / (1 + 3))
    assert rollout(chain, 3) == (4, 1 / (1 + 1))
    assert rollout(chain, 4) == (4, 1.0)
    dead = make_tree([(0, -1, False), (1, -1, False)])
    assert rollout(dead, 1) == (2, 0.0)


def test_backpropagation_adds_reward_and_visit_on_the_selection_path() -> None:
    """After the first iteration the root and s_r hold one visit and the rollout's reward."""
    tree = make_tree([(0, -1, False), (1, -1, False), (2, -1, True)])
    result = mcts_search(tree, random.Random(0), iterations=1)
    assert result.outcome is SearchOutcome.ITERATIONS
    assert result.visits == (1, 1, 0, 0)
    assert result.values == (pytest.approx(1 / 3), pytest.approx(1 / 3), 0.0, 0.0)


def test_ucb1_uses_exploration_constant_one() -> None:
    """UCB1 = Q/N + 1 * sqrt(ln N_parent / N) by default."""
    assert ucb1(1.0, 2, 8) == pytest.approx(0.5 + math.sqrt(math.log(8) / 2))
    assert ucb1(1.0, 2, 8, c=2.0) == pytest.approx(0.5 + 2 * math.sqrt(math.log(8) / 2))


UCB_TREE = [(0, -1, False), (0, -1, False), (1, -1, False), (3, -1, True), (2, -1, False)]


@pytest.mark.parametrize("seed", range(8))
def test_selection_moves_by_ucb1_once_all_children_are_visited(seed: int) -> None:
    """With every root child visited, selection descends into the best UCB1 child.

    Root children 1 and 2 are tried first (either order); the rollout from 1 reaches the
    goal 4 (reward 1/3), from 2 the dead end 5 (reward 0). Iteration 3 picks 1 (higher
    mean, same bonus) and tries 3 (reward 1/2). Iteration 4 compares 1 (Q 5/6, N 2:
    0.417 + sqrt(ln 3 / 2) = 1.158) with 2 (Q 0, N 1: sqrt(ln 3) = 1.048), goes to 1,
    then 3, and selects the goal 4. Node 5 is never visited. The same for every seed.
    """
    tree = make_tree(UCB_TREE)
    result = mcts_search(tree, random.Random(seed))
    assert result.outcome is SearchOutcome.GOAL
    assert result.path == (0, 1, 3, 4) and result.iterations == 4
    assert_goal_path(tree, result.path)
    assert result.visits == (4, 3, 1, 2, 1, 0)
    expected = (1 / 3 + 1 / 2 + 1, 1 / 3 + 1 / 2 + 1, 0.0, 1 / 2 + 1, 1.0, 0.0)
    assert result.values == pytest.approx(expected)


@pytest.mark.parametrize("seed", range(8))
def test_a_larger_exploration_constant_tries_the_weaker_child(seed: int) -> None:
    """With c = 2, iteration 4 of the tree above prefers child 2 (bonus 2 * sqrt(ln 3) =
    2.096 against 0.417 + 2 * sqrt(ln 3 / 2) = 1.899): it visits the dead end 5, and the
    goal comes one iteration later. So the default (4 iterations) is c = 1."""
    tree = make_tree(UCB_TREE)
    result = mcts_search(tree, random.Random(seed), exploration=2.0)
    assert result.outcome is SearchOutcome.GOAL
    assert result.path == (0, 1, 3, 4) and result.iterations == 5
    assert result.visits == (5, 3, 2, 2, 1, 1)


def test_dead_ends_are_not_revisited() -> None:
    """Exhausted branches are skipped: one iteration per node, every node visited once.

    The root has 30 children; 1..29 are dead-end leaves, 30 leads to 31 and the goal 32.
    Selection tries all 30 root children first (30 iterations); then only 30 is still
    open, so iterations 31 and 32 select 31 and the goal, whatever the seed.
    """
    spec = [(0, -1, False) for _ in range(30)] + [(30, -1, False), (31, -1, True)]
    tree = make_tree(spec)
    for seed in range(10):
        result = mcts_search(tree, random.Random(seed), iterations=10**6)
        assert result.outcome is SearchOutcome.GOAL
        assert result.path == (0, 30, 31, 32) and result.iterations == 32
        assert result.visits[1:30] == (1,) * 29  # each dead end exactly once
        assert_goal_path(tree, result.path)


@pytest.mark.parametrize("seed", range(5))
def test_iteration_budget_is_respected(seed: int) -> None:
    """The goal 31 sits below root child 30 of 30: it can be selected only once every root
    child has been visited, so at iteration 31 exactly. A budget of 2 or 30 ends with
    ITERATIONS, every iteration spent and no path; a budget of 31 ends with the goal."""
    tree = make_tree([(0, -1, False) for _ in range(30)] + [(30, -1, True)])
    for budget in (2, 30):
        result = mcts_search(tree, random.Random(seed), iterations=budget)
        assert result.outcome is SearchOutcome.ITERATIONS and not result.found
        assert result.iterations == budget and result.path == ()
    result = mcts_search(tree, random.Random(seed), iterations=31)
    assert result.outcome is SearchOutcome.GOAL
    assert result.iterations == 31 and result.path == (0, 30, 31)


@st.composite
def random_trees(draw: st.DrawFn) -> StateTree:
    """Random trees of up to 25 nodes with random weights and goal marks (root included)."""
    size = draw(st.integers(1, 25))
    spec = []
    for i in range(1, size + 1):
        parent = draw(st.integers(0, i - 1))
        spec.append((parent, draw(st.floats(-20, 0)), draw(st.booleans())))
    return make_tree(spec, root_goal=draw(st.booleans()))


@settings(max_examples=150, deadline=None)
@given(random_trees(), st.integers(0, 2**16))
def test_property_found_iff_a_goal_exists_and_path_is_a_tree_path(
    tree: StateTree, seed: int
) -> None:
    """With enough iterations the outcome is the one the tree implies: ROOT_IS_GOAL (path
    (0,), no iteration) for a goal root, NO_GOAL_IN_TREE (no path, no iteration) for a
    tree without a goal, else GOAL with a root-to-goal path along tree edges, after at
    most one iteration per non-root node (each iteration visits a new node)."""
    result = mcts_search(tree, random.Random(seed), iterations=10**6)
    if tree.nodes[0].is_goal:
        assert result.outcome is SearchOutcome.ROOT_IS_GOAL
        assert result.path == (0,) and result.iterations == 0
    elif not tree.goal_nodes():
        assert result.outcome is SearchOutcome.NO_GOAL_IN_TREE
        assert result.path == () and result.iterations == 0
    else:
        assert result.outcome is SearchOutcome.GOAL
        assert_goal_path(tree, result.path)
        assert result.path == tree.path_to(result.path[-1])
        assert 1 <= result.iterations <= len(tree.nodes) - 1
        assert sum(v > 0 for v in result.visits[1:]) == result.iterations
