"""Reading derived predicates (``:derived``), ``name?var`` tokens and byte-order marks."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from nsplan.errors import PDDLSemanticError
from nsplan.model.axioms import DerivedRule
from nsplan.pddl import load_domain, load_task, parse_domain, parse_task
from support import DATA

DERIVED = DATA / "derived"
CASES = [("blocksworld", "p01"), ("rooms", "p01")]


def _paths(folder: str, problem: str) -> tuple[Path, Path]:
    return DERIVED / folder / "domain.pddl", DERIVED / folder / f"{problem}.pddl"


def test_rules_are_read_in_file_order_with_their_strata() -> None:
    """Each rule keeps its predicate, typed head and body; components come dependencies
    first (``reachable`` before ``isolated``, which negates it)."""
    domain = load_domain(DERIVED / "rooms" / "domain.pddl")
    assert [r.predicate for r in domain.axioms] == ["reachable", "isolated", "danger", "safe"]
    assert all(isinstance(r, DerivedRule) for r in domain.axioms)
    assert domain.axioms[0].params[0].types == ("room",)
    assert domain.derived_predicates == {"reachable", "isolated", "danger", "safe"}
    order = [p for comp in domain.axiom_order for p in comp]
    assert order.index("reachable") < order.index("isolated") < order.index("safe")
    assert order.index("reachable") < order.index("danger")
    assert not domain.derived_predicates & domain.static_predicates


def test_untyped_head_takes_the_declared_types() -> None:
    """``(:derived (above ?x ?y) ...)`` ranges over blocks, as ``(above ?x - block ...)``."""
    domain = load_domain(DERIVED / "blocksworld" / "domain.pddl")
    above = next(r for r in domain.axioms if r.predicate == "above")
    assert [p.types for p in above.params] == [("block",), ("block",)]


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_roundtrip_keeps_rules_and_derived_goals(case: tuple[str, str]) -> None:
    """Writing the problem back and reading it again gives an equal task, rules included."""
    task = load_task(*_paths(*case))
    again = parse_task(task.domain_pddl, task.problem_pddl())
    assert again == task
    assert again.domain.axioms == task.domain.axioms
    assert again.problem_pddl() == task.problem_pddl()


def test_rooms_goal_keeps_derived_literals() -> None:
    """A derived goal atom and a negated one are goal literals like basic ones."""
    task = load_task(*_paths("rooms", "p01"))
    goal = {str(lit) for lit in task.goal}
    assert {"(isolated r4)", "(safe)", "(not (danger))"} <= goal
    assert "(not (danger))" in task.problem_pddl()


def test_unstratifiable_domain_is_refused_naming_the_predicates() -> None:
    """A cycle through a negation cannot be stratified: a semantic error names both."""
    path = DERIVED / "errors" / "unstratified-domain.pddl"
    with pytest.raises(PDDLSemanticError, match="not stratifiable") as info:
        load_domain(path)
    message = str(info.value)
    assert "'losing'" in message and "'winning'" in message
    assert str(path) in message


_HEAD = """(define (domain d) (:requirements :strips :negative-preconditions :derived-predicates)
  (:predicates (p ?x) (q ?x) (r ?x))
"""


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("(:derived (s ?x) (p ?x))", "derived predicate 's' is not declared in :predicates"),
        ("(:derived (q ?x ?y) (p ?x))", "derived predicate 'q' takes 1 argument"),
        ("(:derived (q ?x) (p ?y))", "undeclared variable ?y"),
        (
            "(:derived (q ?x) (p ?x)) (:action a :parameters (?x) :effect (q ?x))",
            "effect of 'a': derived predicate 'q' cannot be changed by an action",
        ),
        (
            "(:derived (q ?x) (p ?x)) (:action a :parameters (?x) :effect (not (q ?x)))",
            "effect of 'a': derived predicate 'q' cannot be changed by an action",
        ),
        ("(:derived (q ?x) (not (q ?x)))", "'q' depends negatively on 'q'"),
    ],
)
def test_bad_rules_are_refused_with_what_is_wrong(body: str, message: str) -> None:
    """Undeclared, wrong-arity, action-changed and self-negating derived predicates."""
    with pytest.raises(PDDLSemanticError, match=re.escape(message)):
        parse_domain(_HEAD + body + ")")


def test_positive_recursion_and_negation_of_a_lower_stratum_are_accepted() -> None:
    """``q`` recursive through itself, ``r`` negating ``q``: stratified, read fine."""
    domain = parse_domain(
        _HEAD + "(:derived (q ?x) (or (p ?x) (exists (?y) (and (q ?y) (p ?x)))))"
        "(:derived (r ?x) (not (q ?x))))"
    )
    assert domain.axiom_order == (("q",), ("r",))


def test_init_cannot_set_a_derived_atom() -> None:
    """Derived atoms are computed: an init fact of a derived predicate is an error."""
    domain = parse_domain(_HEAD + "(:derived (q ?x) (p ?x)))")
    problem = "(define (problem x) (:domain d) (:objects a) (:init (p a) (q a)) (:goal (q a)))"
    with pytest.raises(PDDLSemanticError, match=r"init: \(q a\) sets derived predicate 'q'"):
        parse_task(domain.domain_pddl, problem)


def test_missing_requirement_is_a_warning_or_strict_error() -> None:
    """Without ``:derived-predicates`` the domain is read with a warning (strict: refused)."""
    text = _HEAD.replace(" :derived-predicates", "") + "(:derived (q ?x) (p ?x)))"
    assert any(":derived-predicates" in w for w in parse_domain(text).warnings)
    with pytest.raises(PDDLSemanticError, match="missing requirement :derived-predicates"):
        parse_domain(text, strict=True)


def test_a_question_mark_inside_a_word_starts_a_variable() -> None:
    """``(aircraft?a)`` reads as ``(aircraft ?a)``, as VAL and Fast Downward read it."""
    spaced = (
        "(define (domain d) (:requirements :strips :typing) (:types plane)"
        " (:predicates (aircraft ?a - plane) (flying ?a - plane))"
        " (:action fly :parameters (?a - plane) :precondition (aircraft ?a)"
        " :effect (flying ?a)))"
    )
    glued = spaced.replace("(aircraft ?a", "(aircraft?a").replace("(?a - plane)", "(?a -plane)")
    glued = glued.replace("(flying ?a)))", "(flying?a)))")
    assert "aircraft?a" in glued and "flying?a)))" in glued
    assert parse_domain(glued).schemas == parse_domain(spaced).schemas
    assert parse_domain(glued).predicates == parse_domain(spaced).predicates


def test_a_glued_variable_keeps_error_positions_right() -> None:
    """An error after a glued ``name?var`` is reported at its real line and column."""
    text = "(define (domain d)\n (:predicates (p?x))\n (:action a :parameters (?x)\n  :bogus 1))"
    with pytest.raises(Exception, match="line 4, column 3: unexpected ':bogus'"):
        parse_domain(text)


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    """A UTF-8 BOM before ``(define`` is skipped, in text and in files (domain, problem,
    plan); positions in error messages stay those an editor shows."""
    domain_path, problem_path = _paths("blocksworld", "p01")
    bom = "\ufeff"
    plain = load_task(domain_path, problem_path)
    assert parse_task(bom + domain_path.read_text(), bom + problem_path.read_text()) == plain
    d = tmp_path / "domain.pddl"
    p = tmp_path / "p.pddl"
    d.write_bytes(b"\xef\xbb\xbf" + domain_path.read_bytes())
    p.write_bytes(b"\xef\xbb\xbf" + problem_path.read_bytes())
    task = load_task(d, p)
    assert task == plain
    assert not task.domain_pddl.startswith(bom)
    with pytest.raises(Exception, match="line 1, column 2: unexpected 'domian'"):
        parse_domain(bom + "(domian x)")


def test_a_plan_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    """``read_plan`` drops a BOM at the start of a plan file."""
    from nsplan.model.plan import read_plan

    plan = tmp_path / "p.plan"
    plan.write_bytes(b"\xef\xbb\xbf(unstack c a)\n(put-down c)\n")
    assert [str(s) for s in read_plan(plan)] == ["(unstack c a)", "(put-down c)"]
