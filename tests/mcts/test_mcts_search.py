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


def test_returns_a_goal_path_when_one_exists() -> None:
    """The search returns the path root..goal, and the goal satisfies the subgoal."""
    tree = make_tree(
        [(0, -1, False), (0, -2, False), (1, -1, False), (3, -1, True), (2, -1, False)]
    )
    result = mcts_search(tree, random.Random(0))
    assert result.outcome is SearchOutcome.GOAL
    assert result.path == (0, 1, 3, 4)
    assert tree.nodes[result.path[-1]].is_goal


def test_fails_at_once_when_no_node_is_a_goal() -> None:
    """No goal node: failure without a single iteration."""
    tree = make_tree([(0, -1, False), (1, -1, False), (0, -3, False)])
    result = mcts_search(tree, random.Random(0), iterations=10**6)
    assert result.outcome is SearchOutcome.NO_GOAL_IN_TREE
    assert result.iterations == 0 and not result.found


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


def test_selection_moves_by_ucb1_once_all_children_are_visited() -> None:
    """With every root child visited, selection descends into the best UCB1 child.

    Child 1 leads (by its rollout) to a goal, child 2 to a dead end: once both are visited,
    child 1 has the higher mean and the search continues below it.
    """
    tree = make_tree(
        [(0, -1, False), (0, -1, False), (1, -1, False), (3, -1, True), (2, -1, False)]
    )
    result = mcts_search(tree, random.Random(3))
    assert result.path == (0, 1, 3, 4)
    assert result.iterations <= 4


def test_dead_ends_are_not_revisited() -> None:
    """Exhausted branches are skipped: the search ends within one iteration per node."""
    spec = [(0, -1, False) for _ in range(30)] + [(30, -1, False), (31, -1, True)]
    tree = make_tree(spec)
    for seed in range(10):
        result = mcts_search(tree, random.Random(seed), iterations=10**6)
        assert result.found and result.iterations <= len(tree.nodes)


def test_iteration_budget_is_respected() -> None:
    """The search stops after the iteration budget, without a path."""
    spec = [(0, -1, False) for _ in range(30)] + [(30, -1, True)]
    result = mcts_search(make_tree(spec), random.Random(0), iterations=2)
    assert result.iterations <= 2
    assert result.outcome in (SearchOutcome.ITERATIONS, SearchOutcome.GOAL)


@st.composite
def random_trees(draw: st.DrawFn) -> StateTree:
    """Random trees of up to 25 nodes with random weights and goal marks."""
    size = draw(st.integers(1, 25))
    spec = []
    for i in range(1, size + 1):
        parent = draw(st.integers(0, i - 1))
        spec.append((parent, draw(st.floats(-20, 0)), draw(st.booleans())))
    return make_tree(spec)


@settings(max_examples=150, deadline=None)
@given(random_trees(), st.integers(0, 2**16))
def test_property_found_iff_a_goal_exists_and_path_is_a_tree_path(
    tree: StateTree, seed: int
) -> None:
    """With enough iterations the search finds a goal exactly when the tree has one, the
    path follows tree edges from the root, and no more iterations than nodes are spent."""
    result = mcts_search(tree, random.Random(seed), iterations=10**6)
    assert result.found == bool(tree.goal_nodes())
    assert result.iterations <= len(tree.nodes)
    if result.found:
        assert result.path == tree.path_to(result.path[-1])
        assert tree.nodes[result.path[-1]].is_goal
