"""Grounding: single actions on demand, full grounding with pruning, successor generation."""

from __future__ import annotations

import itertools
import random

import pytest

from nsplan.errors import GroundingError, InapplicableActionError
from nsplan.model import GroundAction, Task
from support import DATA, fixture_task


def _brute_force(task: Task) -> set[GroundAction]:
    """Every type-correct grounding, without any pruning."""
    out = set()
    for schema in task.schemas.values():
        domains = [
            sorted({o for t in p.types for o in task.objects_of_type.get(t, ())})
            for p in schema.params
        ]
        for args in itertools.product(*domains):
            try:
                out.add(task.ground(schema.name, args))
            except GroundingError:
                pass
    return out


def test_ground_all_is_sound_and_keeps_every_reachable_action(fixture: tuple[str, str]) -> None:
    """ground_all is a subset of brute force and contains every action a random walk uses."""
    task = fixture_task(*fixture)
    grounded = set(task.ground_all())
    everything = _brute_force(task)
    assert grounded <= everything
    rng = random.Random(0)
    for _ in range(20):
        state = task.init
        for _ in range(30):
            applicable = [a for a in everything if a.applicable(state)]
            if not applicable:
                break
            a = rng.choice(sorted(applicable, key=str))
            assert a in grounded, f"reachable action {a} was pruned"
            state = a.apply(state)


def test_static_pruning_removes_impossible_actions() -> None:
    """In gripper, (move ball1 ball2) is type-incorrect via static predicates and is pruned."""
    task = fixture_task("gripper", "p01")
    names = {str(a) for a in task.ground_all()}
    assert "(move rooma roomb)" in names
    assert not any("ball1" in n and n.startswith("(move") for n in names)
    assert len(task.ground_all()) < len(_brute_force(task))


def test_successor_generator_matches_brute_force(fixture: tuple[str, str]) -> None:
    """The successor generator finds exactly the applicable ground actions, in fixed order."""
    task = fixture_task(*fixture)
    gen = task.successor_generator()
    rng = random.Random(1)
    state = task.init
    for _ in range(50):
        expected = [a for a in task.ground_all() if a.applicable(state)]
        got = gen.applicable(state)
        assert got == expected
        if not got:
            break
        state = rng.choice(got).apply(state)


def test_apply_inapplicable_raises_typed_error() -> None:
    """apply on a state where a precondition is false raises, naming the precondition."""
    task = fixture_task("blocksworld", "p01")
    with pytest.raises(InapplicableActionError, match=r"\(holding c\)"):
        task.ground("put-down", ("c",)).apply(task.init)


def test_ground_checks_arity_objects_and_types() -> None:
    """Grounding one action checks its name, arity, objects and types."""
    task = fixture_task("logistics", "p01")
    with pytest.raises(GroundingError, match="unknown action"):
        task.ground("teleport", ())
    with pytest.raises(GroundingError, match="takes 3"):
        task.ground("unload", ("pkg1",))
    with pytest.raises(GroundingError, match="unknown object"):
        task.ground("unload", ("pkg9", "truck1", "pos1"))
    a = task.ground("UNLOAD", ("PKG1", "truck1", "pos1"))
    assert a.args == ("pkg1", "truck1", "pos1")


def test_subproblem_grounding_equals_fresh_grounding() -> None:
    """A sub-problem reuses the static grounding yet grounds exactly like a fresh parse."""
    from nsplan.pddl import parse_task

    task = fixture_task("logistics", "p01")
    task.ground_all()
    state = task.ground("load-truck", ("pkg1", "truck1", "pos1")).apply(task.init)
    sub = task.with_problem(init=state, goal=task.goal, name="sub")
    fresh = parse_task(task.domain_pddl, sub.problem_pddl())
    assert sub.ground_all() == fresh.ground_all()
    assert sub._grounding["static"] is task._grounding["static"]
    other = task.with_problem(init=state - {("in-city", ("pos1", "city1"))}, name="changed")
    assert other.ground_all() == parse_task(task.domain_pddl, other.problem_pddl()).ground_all()


def test_problems_with_the_same_objects_share_the_domains_grounding_memo() -> None:
    """Two problems parsed against one Domain with the same objects share grounding work;
    other objects get their own memo."""
    from nsplan.pddl import load_domain, parse_problem

    domain = load_domain(DATA / "blocksworld" / "domain.pddl")
    text = (DATA / "blocksworld" / "p01.pddl").read_text()
    first, second = parse_problem(domain, text), parse_problem(domain, text)
    assert first.ground("pick-up", ("a",)) is second.ground("pick-up", ("a",))
    other = parse_problem(domain, (DATA / "blocksworld" / "p02.pddl").read_text())
    assert other._grounding is not first._grounding or other.objects == first.objects
