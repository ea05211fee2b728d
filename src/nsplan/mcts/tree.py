"""The state tree: the sampled plans coalesced, every action checked in its node's state.

Paper sec. IV-B.2: a node is a state, an edge an action ``a`` from ``s`` to ``s' = T(s, a)``;
the preconditions of every action of every sample are checked in its node's state, and an
inapplicable action is not added while "subsequent actions are removed". Readings chosen:

- The tree is a *prefix tree* of the samples: two samples share an edge when they take the
  same ground action from the same node. The shared edge keeps the best (highest) weight of
  the samples that agree, and counts them. Two different paths that reach the same state
  stay different nodes (it is a tree, not a graph), so the search cannot loop.
- A line that cannot be read, names an unknown action, an unknown object or a wrong arity
  is dropped like an inapplicable action: it and the rest of its sample are not added.
- Every drop is recorded with its reason and how many later steps it cost.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nsplan.errors import GroundingError
from nsplan.mcts.sampling import SampledPlan
from nsplan.model import Atom, GroundAction, State, Task

__all__ = [
    "DropReason",
    "DroppedAction",
    "StateTree",
    "TreeEdge",
    "TreeNode",
    "build_tree",
    "state_difference",
]


class DropReason(enum.Enum):
    """Why a sampled action line did not enter the tree."""

    INAPPLICABLE = "inapplicable"  # a precondition is false in its node's state
    UNKNOWN_ACTION = "unknown-action"  # no schema of that name
    BAD_STEP = "bad-step"  # unknown object, wrong arity or type, violated (in)equality
    UNPARSEABLE = "unparseable"  # the line looks like an action but cannot be read
    TRUNCATED = "truncated"  # the last line, cut off by the token limit


@dataclass(frozen=True, slots=True)
class TreeNode:
    """A node: a state, where it hangs in the tree, and whether it satisfies the subgoal."""

    id: int
    state: State
    parent: int | None
    depth: int
    is_goal: bool
    children: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True)
class TreeEdge:
    """An edge: the action from ``parent`` to ``child``, its best weight, how many agree."""

    parent: int
    child: int
    action: GroundAction
    weight: float
    count: int
    samples: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class DroppedAction:
    """A sampled line that did not enter the tree; ``lost`` later steps went with it."""

    sample: int
    position: int
    text: str
    reason: DropReason
    message: str
    lost: int


@dataclass(frozen=True, slots=True)
class StateTree:
    """The coalesced tree. Node 0 is the root (the sub-problem's initial state).

    ``edges[k]`` leads into node ``k + 1``: every node but the root has exactly one incoming
    edge, so ``edge_into(node)`` is an index computation, not a search.
    """

    nodes: tuple[TreeNode, ...]
    edges: tuple[TreeEdge, ...]
    dropped: tuple[DroppedAction, ...]
    accepted: int

    def edge_into(self, node: int) -> TreeEdge:
        """Return the edge that leads into ``node`` (not the root)."""
        if node <= 0:
            raise ValueError("the root has no incoming edge")
        return self.edges[node - 1]

    def goal_nodes(self) -> tuple[int, ...]:
        """Return the nodes whose state satisfies the subgoal, in id order."""
        return tuple(n.id for n in self.nodes if n.is_goal)

    def path_to(self, node: int) -> tuple[int, ...]:
        """Return the node ids from the root down to ``node``."""
        path = [node]
        while (parent := self.nodes[path[-1]].parent) is not None:
            path.append(parent)
        return tuple(reversed(path))

    def actions_to(self, node: int) -> tuple[GroundAction, ...]:
        """Return the actions on the path from the root to ``node``."""
        return tuple(self.edge_into(n).action for n in self.path_to(node)[1:])

    @property
    def applicable_share(self) -> float:
        """Share of checked action lines that entered the tree (0.0 when none were checked).

        A line is *checked* when it reached its node (its sample's earlier lines all
        entered); the steps lost after a drop were never checked and are not counted. With
        no checked line (the model wrote only prose) nothing applicable was proposed: 0.0,
        and ``checked`` says that the share rests on no line at all.
        """
        return self.accepted / self.checked if self.checked else 0.0

    @property
    def checked(self) -> int:
        """Return how many action lines were checked (entered the tree or were dropped)."""
        return self.accepted + len(self.dropped)

    def drop_counts(self) -> dict[str, int]:
        """Count the drops by reason, every reason listed (zeros included), stable order."""
        counts = {r.value: 0 for r in DropReason}
        for d in self.dropped:
            counts[d.reason.value] += 1
        return counts

    def summary(self) -> dict[str, Any]:
        """Return a JSON-able summary for traces: sizes, drops by reason, goal depth."""
        goals = self.goal_nodes()
        return {
            "nodes": len(self.nodes),
            "edges": len(self.edges),
            "accepted_actions": self.accepted,
            "checked_actions": self.checked,
            "dropped": len(self.dropped),
            "dropped_by_reason": self.drop_counts(),
            "lost_steps": sum(d.lost for d in self.dropped),
            "goal_nodes": len(goals),
            "shallowest_goal_depth": min((self.nodes[g].depth for g in goals), default=None),
            "max_depth": max(n.depth for n in self.nodes),
            "applicable_share": self.applicable_share,
        }

    def to_record(self) -> dict[str, Any]:
        """Return the summary plus the edges and drops, JSON-able."""
        return self.summary() | {
            "edge_list": [
                {
                    "parent": e.parent,
                    "child": e.child,
                    "action": str(e.action),
                    "weight": e.weight,
                    "count": e.count,
                }
                for e in self.edges
            ],
            "dropped_list": [
                {
                    "sample": d.sample,
                    "position": d.position,
                    "text": d.text,
                    "reason": d.reason.value,
                    "message": d.message,
                    "lost": d.lost,
                }
                for d in self.dropped
            ],
        }


def _ground(task: Task, name: str, args: tuple[str, ...]) -> GroundAction | DropReason:
    if name not in task.schemas:
        return DropReason.UNKNOWN_ACTION
    try:
        return task.ground(name, args)
    except GroundingError:
        return DropReason.BAD_STEP


def build_tree(task: Task, plans: Sequence[SampledPlan]) -> StateTree:
    """Coalesce ``plans`` into a state tree rooted at ``task.init``; check every action.

    Samples are inserted in the order given, so node ids (and everything derived from them)
    depend only on the samples, never on hashing.
    """
    states: list[State] = [task.init]
    parents: list[int | None] = [None]
    depths = [0]
    children: list[list[int]] = [[]]
    edge_data: list[list[Any]] = []  # [parent, child, action, weight, count, samples]
    index: dict[tuple[int, GroundAction], int] = {}
    dropped: list[DroppedAction] = []
    accepted = 0
    for plan in plans:
        node = 0
        for pos, sampled in enumerate(plan.steps):
            lost = len(plan.steps) - pos - 1
            if sampled.step is None:
                reason = DropReason.TRUNCATED if sampled.truncated else DropReason.UNPARSEABLE
                dropped.append(
                    DroppedAction(plan.index, pos, sampled.text, reason, "not an action", lost)
                )
                break
            found = _ground(task, sampled.step.name, sampled.step.args)
            if isinstance(found, DropReason):
                message = "no such action" if found is DropReason.UNKNOWN_ACTION else "bad step"
                dropped.append(
                    DroppedAction(plan.index, pos, str(sampled.step), found, message, lost)
                )
                break
            state = states[node]
            if not found.applicable(state):
                message = "false: " + " ".join(found.false_preconditions(state))
                dropped.append(
                    DroppedAction(
                        plan.index, pos, str(found), DropReason.INAPPLICABLE, message, lost
                    )
                )
                break
            accepted += 1
            key = (node, found)
            k = index.get(key)
            if k is None:
                child = len(states)
                states.append(found.apply_unchecked(state))
                parents.append(node)
                depths.append(depths[node] + 1)
                children.append([])
                children[node].append(child)
                edge_data.append([node, child, found, sampled.weight, 1, [plan.index]])
                index[key] = child - 1
                node = child
            else:
                data = edge_data[k]
                data[3] = max(data[3], sampled.weight)
                data[4] += 1
                if plan.index not in data[5]:
                    data[5].append(plan.index)
                node = data[1]
    nodes = tuple(
        TreeNode(i, states[i], parents[i], depths[i], task.is_goal(states[i]), tuple(children[i]))
        for i in range(len(states))
    )
    edges = tuple(TreeEdge(p, c, a, w, n, tuple(s)) for p, c, a, w, n, s in edge_data)
    return StateTree(nodes, edges, tuple(dropped), accepted)


def state_difference(parent: State, child: State) -> tuple[tuple[Atom, ...], tuple[Atom, ...]]:
    """Return the atoms added and deleted from ``parent`` to ``child``, sorted."""
    return tuple(sorted(child - parent)), tuple(sorted(parent - child))
