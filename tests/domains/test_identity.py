"""One answer to "which benchmark domain is this", and every stage follows it (issue 20)."""

from __future__ import annotations

import random

import pytest

from nsplan.baselines.cot import _examples_for
from nsplan.decomposition import decomposition_example
from nsplan.domains import DOMAINS, get_domain, identify
from nsplan.formulation import formulation_example
from nsplan.pddl import parse_domain, parse_problem
from nsplan.robot import primitives_for
from support import DATA


def _reformatted(text: str) -> str:
    """The same domain, written differently: comments dropped, one token per line, renamed."""
    lines = [line.split(";", 1)[0] for line in text.splitlines()]
    return "\n".join(" ".join(lines).replace("(", "(\n").split("\n"))


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_every_registered_domain_is_itself(name: str) -> None:
    """The registry's own text is recognised as its registry name."""
    assert identify(parse_domain(get_domain(name).domain_pddl)) == name


@pytest.mark.parametrize("name", ["blocksworld-new", "gripper-new", "barman-new"])
def test_a_reformatted_renamed_copy_is_the_benchmark_for_every_stage(name: str) -> None:
    """Layout, comments and the domain's own name do not count; every stage agrees."""
    dom = get_domain(name)
    text = _reformatted(dom.domain_pddl.replace(f"(domain {name})", "(domain my-copy)"))
    copy = parse_domain(text)
    assert copy.name == "my-copy" and identify(copy) == name
    problem = dom.generate(n=2 if "barman" not in name else 1, seed=0, index=0).problem_pddl
    task = parse_problem(copy, problem.replace(f"(:domain {name})", "(:domain my-copy)"))
    assert primitives_for(task).name == name  # the domain's robot translator


@pytest.mark.parametrize("name", ["blocksworld-new", "gripper-new", "barman-new"])
def test_an_edited_copy_is_no_benchmark_for_any_stage(name: str) -> None:
    """One action with one more effect is another domain: no stage uses shipped material."""
    dom = get_domain(name)
    text = dom.domain_pddl
    cut = text.index(":effect (and") + len(":effect (and")
    edited = parse_domain(text[:cut] + " (hand-empty)" * ("blocks" in name) + text[cut:])
    if "blocks" not in name:  # add a harmless extra predicate instead
        edited = parse_domain(text.replace("(:predicates", "(:predicates (extra)", 1))
    assert identify(edited) is None
    problem = dom.generate(n=2 if "barman" not in name else 1, seed=0, index=0).problem_pddl
    task = parse_problem(edited, problem)
    assert primitives_for(task).name == "generic"
    assert formulation_example(edited, random.Random(0)).source.startswith("synthetic")
    assert decomposition_example(task).source == "built:random-walk"
    assert _examples_for(task) == ()


def test_the_untyped_ipc_blocksworld_is_blocksworld() -> None:
    """The IPC-2000 text declares no types; it is the registry's blocksworld, as a variant."""
    text = (DATA / "blocksworld" / "domain.pddl").read_text()
    assert identify(parse_domain(text)) == "blocksworld"


def test_a_derived_predicate_variant_is_another_domain() -> None:
    """Blocksworld with clear and handempty derived says something else: not recognised."""
    text = (DATA / "derived" / "blocksworld" / "domain.pddl").read_text()
    assert identify(parse_domain(text)) is None


def test_the_answer_is_memoised_on_the_domain() -> None:
    """Asked twice about one parsed domain, the structure is compared once."""
    domain = parse_domain(get_domain("gripper-new").domain_pddl)
    assert identify(domain) == "gripper-new"
    assert domain.remember("benchmark-identity", lambda: "recomputed") == "gripper-new"


def test_planbench_blocksworld_is_ipc_blocksworld_up_to_names_and_order() -> None:
    """PlanBench writes ``?ob ?underob`` for ``?x ?y`` and its effects in another order."""
    text = (DATA / "planbench" / "blocksworld" / "generated_domain.pddl").read_text()
    assert "?underob" in text
    assert identify(parse_domain(text)) == "blocksworld"
    mystery = DATA / "planbench" / "blocksworld" / "mystery" / "generated_domain.pddl"
    assert identify(parse_domain(mystery.read_text())) is None


def test_renaming_a_variable_inside_one_action_only_keeps_the_domain() -> None:
    """Variables are compared by position: a consistent renaming is the same action, a swap
    of two parameters in one atom is not."""
    text = get_domain("gripper-new").domain_pddl
    assert "?from" in text
    assert identify(parse_domain(text.replace("?from", "?origin"))) == "gripper-new"
    swapped = text.replace(":precondition (at-robot ?r ?from)", ":precondition (at-robot ?r ?to)")
    assert swapped != text and identify(parse_domain(swapped)) is None


def test_two_benchmarks_with_one_structure_are_told_apart_by_name() -> None:
    """Barman-new keeps IPC Barman's actions: the domain's own name decides."""
    assert identify(parse_domain(get_domain("barman").domain_pddl)) == "barman"
    assert identify(parse_domain(get_domain("barman-new").domain_pddl)) == "barman-new"
