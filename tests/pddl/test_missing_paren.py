"""A missing ')' is reported where it is missing, as the pddl library reported it."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.errors import PDDLSyntaxError
from nsplan.pddl import parse_domain

DATA = Path(__file__).parent.parent / "data" / "pddl-errors"


def test_missing_paren_is_named_at_the_next_section() -> None:
    """An action left open: the error points at the next `(:action`, not the end of text."""
    text = (DATA / "missing-paren.pddl").read_text()
    with pytest.raises(PDDLSyntaxError) as info:
        parse_domain(text, "missing-paren.pddl")
    assert (info.value.line, info.value.column) == (13, 3)
    assert "unexpected '('" in str(info.value) and "')'" in str(info.value)


def test_missing_final_paren_is_end_of_text() -> None:
    """With no section opened too deep, the end of text is where the ')' is missing."""
    with pytest.raises(PDDLSyntaxError, match="end of text"):
        parse_domain("(define (domain d) (:predicates (p))", "d.pddl")
