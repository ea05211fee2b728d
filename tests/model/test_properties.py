"""Property tests of the simulator over random walks in every fixture."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nsplan.model import Plan, PlanStep, validate
from support import FIXTURES, fixture_task

TASKS = {f: fixture_task(*f) for f in FIXTURES}


def _walk(task, choices):  # type: ignore[no-untyped-def]
    gen = task.successor_generator()
    state, steps, states = task.init, [], [task.init]
    for c in choices:
        applicable = gen.applicable(state)
        if not applicable:
            break
        action = applicable[c % len(applicable)]
        steps.append(action)
        state = action.apply(state)
        states.append(state)
    return steps, states


def _expected_successor(action, state):  # type: ignore[no-untyped-def]
    """Compute (state - delete) | add from the action's fields alone, conditional effects
    judged in the state before the action: an oracle independent of ``apply``."""
    add, delete = set(action.add), set(action.delete)
    for eff in action.conditional:
        if eff.pre_pos <= state and not (eff.pre_neg & state):
            add |= eff.add
            delete |= eff.delete
    return {a for a in state if a not in delete} | add


def _check_pure(apply, action, before):  # type: ignore[no-untyped-def]
    """Assert that ``apply(action, state)`` neither changes its input nor the action, and
    returns the transition's successor.

    The input is also given as a mutable ``set``: a frozenset cannot change, so only a
    mutable copy can reveal an implementation that updates its argument in place.
    """
    fields = (action.add, action.delete, action.pre_pos, action.pre_neg, action.conditional)
    copies = tuple(tuple(sorted(map(repr, f))) for f in fields)
    probe = set(before)
    result = apply(action, probe)
    assert probe == set(before), "apply changed the state it was given"
    assert set(result) == _expected_successor(action, before)
    assert apply(action, before) == result
    assert tuple(tuple(sorted(map(repr, f))) for f in fields) == copies, "apply changed the action"


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(FIXTURES), st.lists(st.integers(0, 10_000), max_size=40))
def test_apply_is_pure(fixture, choices) -> None:  # type: ignore[no-untyped-def]
    """Applying an action changes neither its input state nor the action, and gives
    (state - delete) | add, the same on every call."""
    task = TASKS[fixture]
    steps, states = _walk(task, choices)
    for action, before in zip(steps, states):
        _check_pure(lambda a, s: a.apply(s), action, before)


def test_purity_check_catches_an_in_place_apply() -> None:
    """The purity check fails for an apply that updates its argument (so it can fail)."""
    task = TASKS[FIXTURES[0]]
    action = task.successor_generator().applicable(task.init)[0]

    def in_place(a, state):  # type: ignore[no-untyped-def]
        state -= a.delete
        state |= a.add
        return frozenset(state)

    with pytest.raises(AssertionError, match="changed the state"):
        _check_pure(in_place, action, task.init)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(FIXTURES), st.lists(st.integers(0, 10_000), max_size=40))
def test_replaying_a_plan_reaches_the_same_state(fixture, choices) -> None:  # type: ignore[no-untyped-def]
    """A walk of applicable actions replays from its start to the same final state, twice."""
    task = TASKS[fixture]
    steps, states = _walk(task, choices)
    plan = Plan(tuple(PlanStep(a.name, a.args) for a in steps))
    first = validate(task, plan)
    second = validate(task, plan)
    assert first.failure is None and first.steps_applied == len(steps)
    assert first.final_state == second.final_state == states[-1]
