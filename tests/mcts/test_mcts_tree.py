"""The state tree: samples coalesced, every action checked in its node's state."""

from __future__ import annotations

import math

import pytest

from mcts.mcts_support import generated, sample
from nsplan.llm import Completion, FinishReason, Sample, Usage
from nsplan.mcts import DropReason, build_tree, parse_samples
from nsplan.model import Task


@pytest.fixture(scope="module")
def task() -> Task:
    """Blocksworld-new, 2 blocks: b2 on b1, b1 on t1, six free positions."""
    return generated("blocksworld-new", 2)[0]


def _tree(task: Task, *texts: str, logprob: float = -0.5):  # type: ignore[no-untyped-def]
    completion = Completion(
        tuple(sample(i, t, logprob) for i, t in enumerate(texts)), Usage(), "scripted"
    )
    plans, kind = parse_samples(task, completion)
    return build_tree(task, plans), kind


def test_shared_prefixes_merge_and_count_agreeing_samples(task: Task) -> None:
    """Two samples that start alike share their first edges; the edge counts both."""
    tree, _ = _tree(
        task,
        "(unstack b2 b1)\n(put-down b2 p1)\n(pick-up b1 t1)",
        "(unstack b2 b1)\n(put-down b2 p1)\n(pick-up b1 t1)\n(stack b1 b2)",
        "(unstack b2 b1)\n(put-down b2 p2)",
    )
    assert len(tree.nodes) == 1 + 4 + 1  # root, the 4-step path, one branch at depth 2
    assert [e.count for e in tree.edges[:4]] == [3, 2, 2, 1]
    assert tree.edges[0].samples == (0, 1, 2)
    assert tree.nodes[1].children == (2, 5)
    assert tree.dropped == ()
    assert tree.accepted == 3 + 4 + 2
    assert tree.goal_nodes() == ()  # b1 on b2 but b2 on p1, not on t1
    assert tree.nodes[4].depth == 4


def test_goal_node_is_marked(task: Task) -> None:
    """A node whose state satisfies the subgoal is marked as a goal, others are not."""
    plan = "(unstack b2 b1)\n(put-down b2 p1)\n(pick-up b1 t1)\n(stack b1 b2)\n(unstack b1 b2)"
    plan += "\n(put-down b1 p2)\n(pick-up b2 p1)\n(put-down b2 t1)\n(pick-up b1 p2)\n(stack b1 b2)"
    tree, _ = _tree(task, plan)
    assert tree.goal_nodes() == (10,)
    assert tree.actions_to(10)[-1].name == "stack"
    assert tree.path_to(10) == tuple(range(11))


def test_inapplicable_action_prunes_its_suffix(task: Task) -> None:
    """An inapplicable action is not added, and the rest of its sample is dropped."""
    tree, _ = _tree(task, "(unstack b2 b1)\n(pick-up b1 t1)\n(put-down b2 p1)\n(pick-up b1 t1)")
    assert len(tree.edges) == 1  # only (unstack b2 b1): the hand is full for pick-up
    (drop,) = tree.dropped
    assert drop.reason is DropReason.INAPPLICABLE
    assert drop.position == 1 and drop.lost == 2
    assert "(hand-empty)" in drop.message
    assert tree.applicable_share == pytest.approx(1 / 2)


def test_unknown_actions_objects_and_garbage_are_dropped_with_a_reason(task: Task) -> None:
    """Unknown actions, unknown objects and malformed lines each drop their sample's rest."""
    tree, _ = _tree(
        task,
        "(fly b2 b1)\n(unstack b2 b1)",
        "(unstack b2 b9)",
        "(unstack b2 b1)\n(put-down b2 (p1)\n(pick-up b1 t1)",
        "Sure! Here is the plan:\n1. (unstack b2 b1)\n2. (put-down b2 p3)",
    )
    reasons = [d.reason for d in tree.dropped]
    assert reasons == [DropReason.UNKNOWN_ACTION, DropReason.BAD_STEP, DropReason.UNPARSEABLE]
    assert tree.drop_counts()["unknown-action"] == 1
    # The prose line is skipped, the numbered lines are read: 2 steps of sample 3.
    assert tree.edges[0].count == 2 and len(tree.nodes[1].children) == 1


@pytest.mark.parametrize("finish", [FinishReason.LENGTH, FinishReason.TIME])
def test_truncated_last_line_is_recorded_as_truncated(task: Task, finish: FinishReason) -> None:
    """A last line cut by the token limit or by the deadline is dropped as truncated, not
    read as an action (``put-down b2 p1`` is a whole action; the sample was stopped)."""
    text = "(unstack b2 b1)\n(put-down b2 p1"
    cut = Sample(0, text, sample(0, text).tokens, finish)
    plans, _ = parse_samples(task, Completion((cut,), Usage(), "scripted"))
    tree = build_tree(task, plans)
    assert [d.reason for d in tree.dropped] == [DropReason.TRUNCATED]


def test_weights_are_summed_token_logprobs_and_the_best_is_kept(task: Task) -> None:
    """An action's weight sums the log-probabilities of the tokens spelling it; a shared
    edge keeps the highest weight of the samples that agree."""
    low = sample(0, "1. (unstack b2 b1)", lambda ch: -1.0)
    high = sample(1, "(unstack b2 b1)", lambda ch: -0.25 if ch != " " else -0.5)
    plans, kind = parse_samples(task, Completion((low, high), Usage(), "scripted"))
    assert kind == "logprob"
    text = "(unstack b2 b1)"
    assert plans[0].steps[0].weight == pytest.approx(-1.0 * len(text))  # numbering not counted
    assert plans[1].steps[0].weight == pytest.approx(-0.25 * (len(text) - 2) - 0.5 * 2)
    tree = build_tree(task, plans)
    assert tree.edges[0].weight == pytest.approx(plans[1].steps[0].weight)


def test_without_logprobs_weights_are_frequencies(task: Task) -> None:
    """A backend without log-probabilities gives frequency log-weights, said so."""
    a = Sample(0, "(unstack b2 b1)\n(put-down b2 p1)", (), FinishReason.STOP)
    b = Sample(1, "(unstack b2 b1)\n(put-down b2 p2)", (), FinishReason.STOP)
    plans, kind = parse_samples(task, Completion((a, b), Usage(), "scripted"))
    assert kind == "frequency"
    assert plans[0].steps[0].weight == 0.0  # in every sample: log(1)
    assert plans[0].steps[1].weight == pytest.approx(math.log(0.5))


def test_tree_is_independent_of_hash_seed_order(task: Task) -> None:
    """Node ids follow sample order: the same samples always give the same tree."""
    texts = ("(unstack b2 b1)\n(put-down b2 p4)", "(unstack b2 b1)\n(put-down b2 p1)")
    one, _ = _tree(task, *texts)
    two, _ = _tree(task, *texts)
    assert one.to_record() == two.to_record()
    assert str(one.edges[1].action) == "(put-down b2 p4)"
