"""Lifting action effects: plain, conditional and quantified effects, and action costs."""

from __future__ import annotations

import pytest

from nsplan.errors import PDDLSemanticError, UnsupportedPDDLError
from nsplan.model.schema import ActionSchema
from nsplan.pddl import parse_domain

REQS = ":strips :typing :conditional-effects :universal-preconditions :action-costs"


def _action(effect: str, extra: str = "") -> ActionSchema:
    text = f"""(define (domain d) (:requirements {REQS} :derived-predicates)
      (:types thing)
      (:predicates (p ?x - thing) (q ?x - thing) (r) (d ?x - thing))
      (:functions (total-cost) - number (weight ?x - thing) - number)
      {extra}
      (:action a :parameters (?x - thing) :precondition (p ?x) :effect {effect}))"""
    return parse_domain(text).schemas["a"]


def test_plain_effects_are_adds_and_deletes() -> None:
    """Unconditional literals go straight to add and delete, in the order written."""
    schema = _action("(and (q ?x) (not (p ?x)) (r))")
    assert [t.predicate for t in schema.add] == ["q", "r"]
    assert [t.predicate for t in schema.delete] == ["p"]
    assert schema.effects == ()


def test_when_and_forall_become_nested_effects() -> None:
    """A conditional or quantified literal is a nested effect carrying its condition."""
    schema = _action("(and (when (q ?x) (r)) (forall (?y - thing) (not (q ?y))))")
    assert schema.add == () and schema.delete == ()
    when, forall = schema.effects
    assert [t.predicate for t in when.cond_pos] == ["q"] and when.add
    assert [p.name for p in forall.params] == ["?y"] and forall.delete


def test_costs_add_up_constants_and_function_terms() -> None:
    """Constant increases sum; a function term is kept for the problem's values."""
    schema = _action(
        "(and (q ?x) (increase (total-cost) 2) (increase (total-cost) 3)"
        " (increase (total-cost) (weight ?x)))"
    )
    assert schema.cost == 5
    assert [t.predicate for t in schema.cost_terms] == ["weight"]


@pytest.mark.parametrize(
    ("effect", "message"),
    [
        ("(increase (total-cost) -1)", "negative action cost"),
        ("(increase (total-cost) 1.5)", "only integer action costs"),
        ("(when (q ?x) (increase (total-cost) 1))", "conditional action costs"),
        ("(increase (weight ?x) 1)", "numeric effects other than"),
    ],
)
def test_unsupported_numeric_effects_are_named(effect: str, message: str) -> None:
    """Only integer, unconditional total-cost increases are supported; the rest is refused."""
    with pytest.raises(UnsupportedPDDLError, match=message):
        _action(effect)


def test_an_effect_on_a_derived_predicate_is_refused() -> None:
    """Derived atoms follow from their rules: no action may change them."""
    with pytest.raises(PDDLSemanticError, match="cannot be changed by an action"):
        _action("(d ?x)", extra="(:derived (d ?x - thing) (p ?x))")
