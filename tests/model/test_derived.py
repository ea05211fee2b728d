"""Derived predicates in the grounded model: fixpoint, applicability, goals, validation."""

from __future__ import annotations

import pytest

from nsplan.model import FailureKind, Plan, validate
from nsplan.model.plan import read_plan
from nsplan.model.task import Task
from nsplan.pddl import load_task, parse_domain, parse_task
from support import DATA

DERIVED = DATA / "derived"


def _task(folder: str) -> Task:
    return load_task(DERIVED / folder / "domain.pddl", DERIVED / folder / "p01.pddl")


def _plan(folder: str) -> Plan:
    return read_plan(DERIVED / folder / "p01.plan")


def test_recursive_rule_reaches_its_fixpoint() -> None:
    """``above`` is the transitive closure of ``on``, however tall the tower."""
    domain = (DERIVED / "blocksworld" / "domain.pddl").read_text()
    problem = (
        "(define (problem tall) (:domain blocksworld-derived) (:objects a b c d e - block)"
        " (:init (on a b) (on b c) (on c d) (on d e) (ontable e)) (:goal (above a e)))"
    )
    task = parse_task(domain, problem)
    full = task.derive(task.init)
    blocks = "abcde"
    above = {(x, y) for i, x in enumerate(blocks) for y in blocks[i + 1 :]}
    assert {a[1] for a in full if a[0] == "above"} == above
    assert {a[1] for a in full if a[0] == "clear"} == {("a",)}
    assert ("handempty", ()) in full
    assert task.is_goal(task.init)
    assert task.derive(full) == full and task.basic(full) == task.init


def test_negation_sees_the_finished_lower_stratum() -> None:
    """``isolated`` is false for every room ``reachable`` reaches, whatever the rule order."""
    task = _task("rooms")
    closed = task.init - {("open", ("r3", "r4")), ("open", ("r4", "r3"))}
    full = task.derive(closed)
    assert {a[1][0] for a in full if a[0] == "reachable"} == {"r1", "r2", "r3"}
    assert {a[1][0] for a in full if a[0] == "isolated"} == {"r4"}
    assert ("danger", ()) in full and ("safe", ()) not in full
    lit = frozenset(closed | {("lit", (r,)) for r in ("r1", "r2", "r3")})
    assert ("danger", ()) not in task.derive(lit) and ("safe", ()) in task.derive(lit)


@pytest.mark.parametrize("folder", ["blocksworld", "rooms"])
def test_reference_plans_are_valid(folder: str) -> None:
    """The fixtures' plans reach their derived goals; states carry basic atoms only."""
    task = _task(folder)
    report = validate(task, _plan(folder))
    assert report.valid, report.describe()
    assert report.cost == len(_plan(folder))
    assert not any(a[0] in task.domain.derived_predicates for a in report.final_state)
    assert task.is_goal(report.final_state)
    assert not task.is_goal(task.init)


def test_false_derived_precondition_is_reported_like_any_other() -> None:
    """Surveying while a reachable room is dark fails on ``(not (danger))``."""
    task = _task("rooms")
    report = validate(task, Plan.of(["(switch-on r1)", "(survey)"]))
    assert report.failure is not None
    assert report.failure.kind is FailureKind.PRECONDITION
    assert report.failure.index == 1
    assert report.failure.false_preconditions == ("(not (danger))",)


def test_false_positive_derived_precondition_is_named() -> None:
    """Picking up a covered block fails on its derived ``(clear a)``."""
    task = _task("blocksworld")
    report = validate(task, Plan.of(["(pick-up a)"]))
    assert report.failure is not None
    assert report.failure.false_preconditions == ("(clear a)",)
    assert "false preconditions (clear a)" in report.describe()


def test_unmet_derived_goal_is_a_goal_failure() -> None:
    """Every step applies but ``r4`` is still reachable: the derived goal is unmet."""
    task = _task("rooms")
    steps = [s for s in _plan("rooms") if str(s) != "(close-door r3 r4)"]
    steps = [s for s in steps if str(s) != "(survey)"]
    report = validate(task, Plan(tuple(steps)))
    assert report.kind is FailureKind.GOAL
    unmet = {str(g) for g in report.unmet_goals}
    assert {"(isolated r4)", "(safe)", "(not (danger))", "(surveyed r3)"} == unmet


def test_conditional_effect_with_a_derived_condition() -> None:
    """``survey`` marks just the rooms reachable when it runs."""
    task = _task("rooms")
    report = validate(task, _plan("rooms"))
    surveyed = {a[1][0] for a in report.final_state if a[0] == "surveyed"}
    assert surveyed == {"r1", "r2", "r3"}


def test_validate_from_a_state_with_derived_atoms_recomputes_them() -> None:
    """A start state that carries (stale) derived atoms is judged on its basic atoms."""
    task = _task("blocksworld")
    stale = task.init | {("clear", ("a",))}
    report = validate(task, Plan.of(["(pick-up a)"]), state=stale)
    assert report.failure is not None and report.failure.false_preconditions == ("(clear a)",)


def test_grounding_keeps_actions_needing_derived_atoms() -> None:
    """Relaxed reachability fires the rules: actions needing ``clear``/``handempty`` stay."""
    task = _task("blocksworld")
    names = {str(a) for a in task.ground_all()}
    assert "(pick-up b)" in names and "(unstack c a)" in names and "(stack a d)" in names
    gen = task.successor_generator()
    applicable = {str(a) for a in gen.applicable(task.derive(task.init))}
    assert applicable == {"(pick-up b)", "(pick-up d)", "(unstack c a)"}


def test_rule_needing_an_unreachable_atom_keeps_its_actions_out() -> None:
    """An action needing a derived atom whose rule can never fire is not ground."""
    domain = parse_domain(
        "(define (domain d) (:requirements :strips :derived-predicates)"
        " (:predicates (p) (never) (q) (done))"
        " (:derived (q) (and (p) (never)))"
        " (:action a :parameters () :precondition (q) :effect (done))"
        " (:action b :parameters () :precondition (p) :effect (done)))"
    )
    task = parse_task(
        domain.domain_pddl, "(define (problem x) (:domain d) (:init (p)) (:goal (done)))"
    )
    assert [str(a) for a in task.ground_all()] == ["(b)"]


def test_a_domain_without_rules_is_unchanged() -> None:
    """Without derived predicates ``derive`` and ``basic`` return the state itself."""
    task = load_task(DATA / "blocksworld" / "domain.pddl", DATA / "blocksworld" / "p01.pddl")
    assert task.axioms is None
    assert task.derive(task.init) is task.init and task.basic(task.init) is task.init


def test_derived_result_does_not_depend_on_rule_order() -> None:
    """Rules listed higher stratum first give the same closure (strata, not file order)."""
    text = (DERIVED / "rooms" / "domain.pddl").read_text()
    start = text.index("  (:derived (reachable")
    end = text.index("  (:action move")
    rules = text[start:end]
    reordered = (
        text[:start]
        + rules[rules.index("  (:derived (isolated") :]
        + rules[: rules.index("  (:derived (isolated")]
        + text[end:]
    )
    assert reordered != text
    problem = (DERIVED / "rooms" / "p01.pddl").read_text()
    a = parse_task(text, problem)
    b = parse_task(reordered, problem)
    state = a.init - {("open", ("r2", "r3")), ("open", ("r3", "r2"))}
    assert a.derive(state) == b.derive(state)
    assert validate(b, _plan("rooms")).valid


def _naive_derive(task: Task, state: frozenset[tuple[str, tuple[str, ...]]]) -> frozenset:
    """Sweep every ground rule, stratum by stratum, until nothing changes (the definition)."""
    axioms = task.axioms
    assert axioms is not None
    current = set(task.basic(state))
    for comp in task.domain.axiom_order:
        rules = [(h, b) for h, b in axioms.rules if h[0] in comp]
        changed = True
        while changed:
            changed = False
            for head, body in rules:
                if head not in current and body.holds(current):
                    current.add(head)
                    changed = True
    return frozenset(current)


_WIDE = """(define (domain wide) (:requirements :strips :negative-preconditions :derived-predicates
  :disjunctive-preconditions :universal-preconditions :existential-preconditions)
  (:predicates (p ?x) (q ?x) (r ?x ?y) (all-ok) (some-bad) (linked ?x ?y))
  (:derived (all-ok) (forall (?x) (or (p ?x) (q ?x))))
  (:derived (some-bad) (not (all-ok)))
  (:derived (linked ?x ?y) (or (r ?x ?y) (exists (?z) (and (linked ?x ?z) (r ?z ?y)))))
  (:action flip :parameters (?x) :precondition (not (p ?x)) :effect (p ?x))
  (:action mark :parameters (?x) :effect (q ?x))
  (:action link :parameters (?x ?y) :effect (r ?x ?y)))"""


@pytest.mark.parametrize("objects", [3, 8])
def test_fast_closure_equals_the_naive_fixpoint_on_random_states(objects: int) -> None:
    """On seeded random states the worklist over expanded clauses gives the definition's
    result; 8 objects make ``all-ok``'s body too large to expand (2^8 conjunctions), so
    the formula path is checked too."""
    import random

    names = [f"o{i}" for i in range(objects)]
    problem = (
        f"(define (problem x) (:domain wide) (:objects {' '.join(names)}) (:init) (:goal (all-ok)))"
    )
    cases = [parse_task(_WIDE, problem), _task("blocksworld"), _task("rooms")]
    formulas = sum(1 for clause in cases[0].axioms._clauses if clause[3] is not None)
    assert (formulas > 0) is (objects == 8)
    rng = random.Random(objects)
    for task in cases:
        pool = sorted(
            {a for act in task.ground_all() for a in act.pre_pos | act.pre_neg | act.add}
            - {a for a in task.derive(task.init) if a[0] in task.domain.derived_predicates}
        )
        basic = [a for a in pool if a[0] not in task.domain.derived_predicates]
        for _ in range(40):
            state = frozenset(a for a in basic if rng.random() < 0.4) | task.static_facts
            assert task.derive(state) == _naive_derive(task, state)


def test_a_subproblem_from_a_derived_state_keeps_basic_atoms() -> None:
    """``with_problem(init=derive(s))`` drops the derived atoms, so its text reads back."""
    task = _task("blocksworld")
    sub = task.with_problem(init=task.derive(task.init), name="sub")
    assert sub.init == task.init
    assert parse_task(task.domain_pddl, sub.problem_pddl()).init == task.init
