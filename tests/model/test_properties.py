"""Property tests of the simulator over random walks in every fixture."""

from __future__ import annotations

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


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(FIXTURES), st.lists(st.integers(0, 10_000), max_size=40))
def test_apply_is_pure(fixture, choices) -> None:  # type: ignore[no-untyped-def]
    """Applying an action never changes its input state and always gives the same result."""
    task = TASKS[fixture]
    steps, states = _walk(task, choices)
    for action, before in zip(steps, states):
        snapshot = frozenset(before)
        first = action.apply(before)
        assert before == snapshot
        assert action.apply(before) == first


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
