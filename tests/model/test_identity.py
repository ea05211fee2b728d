"""Content hashes: a problem is named by its init and goal, never by its seed or fact order."""

from __future__ import annotations

from dataclasses import replace

from nsplan.model import Literal, Task, atom, content_hash, problem_hash
from nsplan.policy.data import load_generated


def _bw2(seed: int, index: int) -> Task:
    return load_generated("blocksworld-new", 2, seed, index)


def test_fact_and_goal_order_do_not_change_the_hash() -> None:
    init = [atom("on", "a", "b"), atom("clear", "a"), atom("ontable", "b")]
    goal = [Literal(atom("on", "b", "a")), Literal(atom("clear", "b"), positive=False)]
    first = content_hash("blocksworld-new", init, goal)
    assert content_hash("blocksworld-new", reversed(init), reversed(goal)) == first
    task = _bw2(0, 0)
    shuffled = replace(task, goal=tuple(reversed(task.goal)), name="another-name")
    assert problem_hash(shuffled) == problem_hash(task)
    assert problem_hash(task) == content_hash(task.domain_name, task.init, task.goal)


def test_a_changed_fact_goal_or_domain_changes_the_hash() -> None:
    init = [atom("on", "a", "b"), atom("clear", "a")]
    goal = [Literal(atom("on", "b", "a"))]
    base = content_hash("blocksworld-new", init, goal)
    assert content_hash("blocksworld-new", [atom("on", "b", "a"), atom("clear", "a")], goal) != base
    assert content_hash("blocksworld-new", init[:1], goal) != base
    assert content_hash("blocksworld-new", init, [Literal(goal[0].atom, False)]) != base
    assert content_hash("blocksworld-new", init, [*goal, Literal(atom("clear", "a"))]) != base
    assert content_hash("gripper-new", init, goal) != base
    # A fact moved from the state to the goal is another sub-problem.
    assert content_hash("blocksworld-new", init[:1], [*goal, Literal(init[1])]) != base
    task = _bw2(0, 0)
    fact = next(iter(task.init))
    assert problem_hash(task.with_problem(init=task.init - {fact})) != problem_hash(task)


def test_two_seeds_that_generate_the_same_problem_get_the_same_hash() -> None:
    """Blocksworld-new n = 2 has two problems: seed 0's first reappears under seed 1000."""
    seed0 = _bw2(0, 0)
    same = [
        t
        for t in (_bw2(1000, i) for i in range(10))
        if t.init == seed0.init and set(t.goal) == set(seed0.goal)
    ]
    assert same, "no seed-1000 problem among the first ten equals seed 0's first"
    assert same[0].name != seed0.name  # different seeds, different names ...
    assert problem_hash(same[0]) == problem_hash(seed0)  # ... one problem
    other = next(t for t in (_bw2(1000, i) for i in range(10)) if t.init != seed0.init)
    assert problem_hash(other) != problem_hash(seed0)
