"""Robot programs: every benchmark domain gets its deterministic translator, and programs replay."""

from __future__ import annotations

import ast

import pytest

from nsplan.domains import DOMAINS, identify
from nsplan.errors import ConfigError, InvalidPlanError
from nsplan.model import Plan
from nsplan.robot import check_program, primitives_for, translate
from robot.robot_support import benchmark

DOMAIN_NAMES = list(DOMAINS)


@pytest.mark.parametrize("name", DOMAIN_NAMES)
def test_auto_uses_the_domain_translator_and_replays_the_plan(name: str) -> None:
    """ "auto" recognises each benchmark domain, and the program makes one call per step."""
    task, plan = benchmark(name)
    program = translate(task, plan)
    assert identify(task.domain) == name
    assert program.translator == "domain"
    assert program.domain == name
    assert len(program.calls) == len(plan)
    assert program.calls == program.primitives.expected_calls(plan)
    again = check_program(program.source, task, plan, primitives=program.primitives)
    assert again.calls == program.calls
    ast.parse(program.source)  # valid Python text


@pytest.mark.parametrize("name", DOMAIN_NAMES)
def test_generic_translator_has_one_primitive_per_schema(name: str) -> None:
    """The generic translator names one primitive per action schema, with every argument."""
    task, plan = benchmark(name)
    program = translate(task, plan, translator="generic")
    assert program.translator == "generic"
    assert {p.name for p in program.primitives.primitives} == {
        s.replace("-", "_") for s in task.schemas
    }
    for (prim, args), step in zip(program.calls, plan.steps, strict=True):
        assert prim == step.name.replace("-", "_")
        assert args == step.args


def test_blocksworld_new_calls_are_pick_and_place() -> None:
    """Blocksworld-new: pick-up/unstack become pick(block), put-down/stack place(block, where)."""
    task, _ = benchmark("blocksworld-new")
    plan = Plan.of(["(unstack b1 b2)", "(put-down b1 p1)"])
    prims = primitives_for(task)
    assert prims.expected_calls(plan) == (("pick", ("b1",)), ("place", ("b1", "p1")))


def test_ipc_blocksworld_put_down_goes_to_the_table() -> None:
    """The IPC form has no positions, so put-down becomes place(block, "table")."""
    task, plan = benchmark("blocksworld")
    program = translate(task, plan)
    put_downs = [c for c, s in zip(program.calls, plan.steps, strict=True) if s.name == "put-down"]
    assert put_downs and all(c[0] == "place" and c[1][1] == "table" for c in put_downs)


def test_an_invalid_plan_is_refused_with_the_validators_message() -> None:
    """A plan that does not validate is never translated."""
    task, plan = benchmark("blocksworld-new")
    broken = Plan(plan.steps[1:])
    with pytest.raises(InvalidPlanError, match="plan invalid: step 1"):
        translate(task, broken)


def test_domain_translator_for_an_unknown_domain_is_a_config_error() -> None:
    """Asking for a domain translator where none fits says so; auto falls back to generic."""
    from support import fixture_task

    task = fixture_task("logistics", "p01")
    with pytest.raises(ConfigError, match="no domain translator"):
        primitives_for(task, "domain")
    assert primitives_for(task).name == "generic"


def test_generic_names_stay_distinct_and_valid_python() -> None:
    """Schemas whose Python names clash, or are keywords, still get distinct identifiers."""
    from nsplan.pddl import parse_task

    domain = """(define (domain clash) (:requirements :strips)
      (:predicates (p) (q))
      (:action pick-up :parameters () :precondition (p) :effect (and (q) (not (p))))
      (:action pick_up :parameters () :precondition (q) :effect (p))
      (:action if :parameters () :precondition (p) :effect (p)))"""
    problem = "(define (problem c1) (:domain clash) (:init (p)) (:goal (q)))"
    task = parse_task(domain, problem)
    prims = primitives_for(task, "generic")
    names = [p.name for p in prims.primitives]
    assert len(set(names)) == 3
    assert all(n.isidentifier() for n in names) and "if_" in names
    program = translate(task, Plan.of(["(pick-up)"]), translator="generic")
    assert check_program(program.source, task, Plan.of(["(pick-up)"]), primitives=prims).calls
