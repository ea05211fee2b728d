"""Plan sampling: lenient line parsing and action weights from token log-probabilities."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcts.mcts_support import generated
from nsplan.llm import Completion, FinishReason, Sample, Token, Usage, span_logprob
from nsplan.mcts import domain_summary, parse_samples
from nsplan.mcts.sampling import _span_weight
from nsplan.model import PlanStep, Task


@pytest.fixture(scope="module")
def task() -> Task:
    """Blocksworld-new with two blocks."""
    return generated("blocksworld-new", 2)[0]


def _parse(task: Task, text: str) -> list[PlanStep | None]:
    sample = Sample(0, text, (Token(text, -1.0, 0),) if text else (), FinishReason.STOP)
    plans, _ = parse_samples(task, Completion((sample,), Usage(), "scripted"))
    return [s.step for s in plans[0].steps]


def test_lenient_parsing_reads_numbered_bulleted_bare_and_upper_case_lines(task: Task) -> None:
    """Numbering, bullets, prose around one action, upper case and bare lines are read."""
    text = (
        "Here is my plan:\n\n1. (UNSTACK b2 b1)\n- (put-down b2 p1) ; free b1\n"
        "Step 3: pick-up b1 t1\n```\n(stack   b1  b2)\n"
    )
    assert [str(s) for s in _parse(task, text)] == [
        "(unstack b2 b1)",
        "(put-down b2 p1)",
        "(pick-up b1 t1)",
        "(stack b1 b2)",
    ]


def test_malformed_action_lines_become_unreadable_steps(task: Task) -> None:
    """A line with unbalanced or nested parentheses is an unreadable step (None)."""
    assert _parse(task, "(unstack b2 b1)\n(put-down (b2 p1)") == [
        PlanStep("unstack", ("b2", "b1")),
        None,
    ]


def test_domain_summary_lists_every_schema_with_its_preconditions(task: Task) -> None:
    """The compact domain names each action, its typed parameters and its preconditions."""
    text = domain_summary(task)
    for name in task.schemas:
        assert f"({name} ?" in text
    assert "requires:" in text and "adds:" in text and "deletes:" in text


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.text("ab(\n ", min_size=0, max_size=4), st.floats(-9, 0)), max_size=12),
    st.data(),
)
def test_fast_span_weight_agrees_with_span_logprob(
    pieces: list[tuple[str, float]], data: st.DataObject
) -> None:
    """The bisecting span weight equals nsplan.llm.span_logprob on every span."""
    tokens, pos = [], 0
    for text, logprob in pieces:
        tokens.append(Token(text, logprob, pos))
        pos += len(text)
    text = "".join(t for t, _ in pieces)
    sample = Sample(0, text, tuple(tokens), FinishReason.STOP)
    lo = data.draw(st.integers(0, len(text)))
    hi = data.draw(st.integers(lo, len(text)))
    starts = [t.offset for t in tokens]
    assert _span_weight(sample, starts, lo, hi) == pytest.approx(span_logprob(sample, lo, hi))
