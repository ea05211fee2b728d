"""Monte Carlo tree search on the fixed state tree (paper sec. IV-B.3): no expansion step.

One iteration is selection, simulation and backpropagation, read from the paper like this:

Selection. "Starting from the root node s_i, we recursively traverse T_i by selecting the
child node with the highest UCB1 score (with an exploration parameter of 1) from the set of
visited nodes. This continues until reaching a node whose all child nodes are visited for the
first time. Then, one of the child nodes is randomly selected, say s_r." Our reading: while
every child of the current node has been visited at least once, move to the child with the
highest ``UCB1 = Q/N + c * sqrt(ln N_parent / N)`` (``c = 1``; ties go to the child sampled
first). Stop at the first node that has a child never visited, and pick ``s_r`` uniformly at
random among its *unvisited* children (UCB1 is undefined for an unvisited child, and picking
among the unvisited ones is what makes each iteration try one new node, as in UCT). If
``s_r`` satisfies the subgoal the search stops at once and returns the path root..s_r.

Dead ends. A visited leaf that is not a goal can give nothing more, so it is *exhausted*, and
so is a node whose children are all exhausted; selection never enters an exhausted child.
This is how the search "never loops on exhausted dead ends": every iteration visits a node
never visited before, so the search ends after at most one iteration per node. When the
root is exhausted the tree holds no reachable goal and the search fails early.

Simulation. From ``s_r`` repeatedly take the child edge with the highest action weight (ties:
more agreeing samples, then the edge sampled first) until a leaf. The reward is ``1/(1+d)``
if that leaf satisfies the subgoal (``d`` = edges from ``s_r`` to the leaf) and 0 otherwise
(read literally: a goal passed on the way to a non-goal leaf earns nothing); it is 1 when
``s_r`` itself satisfies the subgoal.

Backpropagation. The reward and one visit are added to every node on the selection path
root..s_r (the rollout's nodes are simulated, not visited).

Before any iteration: a root that satisfies the subgoal gives the empty plan, and a tree
with no goal node fails at once without spending the budget. All randomness comes from the
``random.Random`` passed in.
"""

from __future__ import annotations

import enum
import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

from nsplan.errors import ConfigError
from nsplan.mcts.tree import StateTree

__all__ = ["EXPLORATION", "SearchOutcome", "SearchResult", "mcts_search", "rollout", "ucb1"]

#: The paper's exploration parameter for UCB1.
EXPLORATION = 1.0


class SearchOutcome(enum.Enum):
    """How a search on a tree ended."""

    GOAL = "goal"  # a goal node was selected: ``path`` leads to it
    ROOT_IS_GOAL = "root-is-goal"  # the subgoal held already: the empty plan
    NO_GOAL_IN_TREE = "no-goal-in-tree"  # failed at once, no iteration spent
    EXHAUSTED = "exhausted"  # every branch is a dead end (cannot happen with a goal node)
    ITERATIONS = "iterations"  # the iteration budget ran out
    TIMEOUT = "timeout"  # the time budget ran out


@dataclass(frozen=True, slots=True)
class SearchResult:
    """The end of a search: the path found (node ids from the root) and the statistics.

    ``visits`` and ``values`` are per node (indexed by node id), for the tree picture.
    """

    outcome: SearchOutcome
    path: tuple[int, ...]
    iterations: int
    visits: tuple[int, ...]
    values: tuple[float, ...]

    @property
    def found(self) -> bool:
        """Tell whether a path to a goal node was found."""
        return self.outcome in (SearchOutcome.GOAL, SearchOutcome.ROOT_IS_GOAL)


def ucb1(value: float, visits: int, parent_visits: int, c: float = EXPLORATION) -> float:
    """Return the UCB1 score of a visited child: mean reward plus ``c`` times the bonus."""
    if visits < 1:
        raise ValueError("UCB1 is defined for visited children only")
    return value / visits + c * math.sqrt(math.log(max(parent_visits, 1)) / visits)


def rollout(tree: StateTree, start: int) -> tuple[int, float]:
    """Follow the highest-weight edges from ``start`` to a leaf; return (leaf, reward)."""
    nodes = tree.nodes
    if nodes[start].is_goal:
        return start, 1.0
    node, depth = start, 0
    while nodes[node].children:
        node = max(
            nodes[node].children,
            key=lambda ch: (tree.edges[ch - 1].weight, tree.edges[ch - 1].count, -ch),
        )
        depth += 1
    return node, (1.0 / (1.0 + depth) if nodes[node].is_goal else 0.0)


def mcts_search(
    tree: StateTree,
    rng: random.Random,
    *,
    iterations: int = 1000,
    exploration: float = EXPLORATION,
    time_limit_s: float | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> SearchResult:
    """Search ``tree`` for a path to a goal node (see the module docstring for the method)."""
    if iterations < 1:
        raise ConfigError(f"MCTS needs at least one iteration, not {iterations}")
    nodes = tree.nodes
    n = len(nodes)
    visits = [0] * n
    values = [0.0] * n
    if nodes[0].is_goal:
        return SearchResult(SearchOutcome.ROOT_IS_GOAL, (0,), 0, tuple(visits), tuple(values))
    if not any(node.is_goal for node in nodes):
        return SearchResult(SearchOutcome.NO_GOAL_IN_TREE, (), 0, tuple(visits), tuple(values))
    exhausted = [False] * n
    deadline = None if time_limit_s is None else clock() + time_limit_s
    done = 0
    outcome = SearchOutcome.ITERATIONS
    found: tuple[int, ...] = ()
    while done < iterations:
        if exhausted[0]:
            outcome = SearchOutcome.EXHAUSTED
            break
        if deadline is not None and done % 64 == 0 and clock() > deadline:
            outcome = SearchOutcome.TIMEOUT
            break
        done += 1
        path = [0]
        node = 0
        while True:
            live = [ch for ch in nodes[node].children if not exhausted[ch]]
            fresh = [ch for ch in live if visits[ch] == 0]
            if fresh:
                node = fresh[0] if len(fresh) == 1 else rng.choice(fresh)
                path.append(node)
                break
            parent_visits = visits[node]
            node = max(
                live, key=lambda ch: ucb1(values[ch], visits[ch], parent_visits, exploration)
            )
            path.append(node)
        s_r = node
        if nodes[s_r].is_goal:
            for v in path:
                visits[v] += 1
                values[v] += 1.0
            outcome, found = SearchOutcome.GOAL, tuple(path)
            break
        _, reward = rollout(tree, s_r)
        for v in path:
            visits[v] += 1
            values[v] += reward
        if not nodes[s_r].children:
            # A visited non-goal leaf is a dead end; close every ancestor left with none open.
            exhausted[s_r] = True
            for v in reversed(path[:-1]):
                if all(exhausted[ch] for ch in nodes[v].children):
                    exhausted[v] = True
                else:
                    break
    return SearchResult(outcome, found, done, tuple(visits), tuple(values))
