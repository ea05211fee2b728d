"""Reading PDDL: every kind of bad input is named precisely, never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.errors import PDDLSemanticError, PDDLSyntaxError, UnsupportedPDDLError
from nsplan.pddl import load_task, parse_task
from support import DATA

BW_DOMAIN = (DATA / "blocksworld" / "domain.pddl").read_text()
BW_P01 = (DATA / "blocksworld" / "p01.pddl").read_text()
LIGHTS = (DATA / "lights" / "domain.pddl").read_text()
LIGHTS_P01 = (DATA / "lights" / "p01.pddl").read_text()
LOG = (DATA / "logistics" / "domain.pddl").read_text()
LOG_P01 = (DATA / "logistics" / "p01.pddl").read_text()


def test_syntax_error_names_file_line_column_and_expected() -> None:
    """A misplaced keyword is reported at its line and column with what was expected."""
    bad = BW_DOMAIN.replace("(:action put-down", "(:action put-down :foo")
    with pytest.raises(PDDLSyntaxError) as info:
        parse_task(bad, BW_P01, domain_source="bw.pddl")
    err = info.value
    assert err.source == "bw.pddl"
    assert err.line == 9 and err.column == 21
    assert "':parameters'" in err.expected
    assert "bw.pddl: syntax error: line 9, column 21" in str(err)


def test_unbalanced_parenthesis_reports_end_of_text() -> None:
    """A missing closing parenthesis says the text ended early."""
    with pytest.raises(PDDLSyntaxError) as info:
        parse_task(BW_DOMAIN.rstrip()[:-2], BW_P01)
    assert "end of text" in str(info.value)
    assert info.value.line is not None and info.value.line >= 20


def test_empty_file_is_a_syntax_error() -> None:
    """An empty problem text is a syntax error at line 1."""
    with pytest.raises(PDDLSyntaxError) as info:
        parse_task(BW_DOMAIN, "  \n")
    assert info.value.line == 1


@pytest.mark.parametrize(
    ("domain", "problem", "message"),
    [
        (
            BW_DOMAIN.replace("(holding ?x)))\n  (:action put", "(holdingx ?x)))\n  (:action put"),
            BW_P01,
            "undeclared predicate 'holdingx'",
        ),
        (
            BW_DOMAIN.replace(
                "(not (ontable ?x)) (not (clear ?x))", "(not (ontable ?x ?x)) (not (clear ?x))"
            ),
            BW_P01,
            "predicate 'ontable' takes 1 argument(s), got 2",
        ),
        (
            BW_DOMAIN.replace("(holding ?x) :effect", "(holding ?z) :effect").replace(
                ":precondition (holding ?x)", ":precondition (holding ?z)"
            ),
            BW_P01,
            "undeclared variable ?z",
        ),
        (BW_DOMAIN, BW_P01.replace("(on c a)", "(on c z)"), "undeclared object 'z'"),
        (BW_DOMAIN, BW_P01.replace("(on c a)", "(on c)"), "takes 2 argument(s), got 1"),
        (BW_DOMAIN, BW_P01.replace("(on c a)", "(onn c a)"), "undeclared predicate 'onn'"),
        (BW_DOMAIN, BW_P01.replace("(:domain blocks)", "(:domain other)"), "is for domain 'other'"),
        (
            LIGHTS.replace(":negative-preconditions ", ""),
            LIGHTS_P01,
            "needs requirement :negative-preconditions",
        ),
        (LIGHTS.replace(" :equality", ""), LIGHTS_P01, "missing requirement :equality"),
        (
            LOG,
            LOG_P01.replace("pkg1 pkg2 - package", "pkg1 pkg2 - parcel"),
            "undeclared type 'parcel'",
        ),
        (
            LOG,
            LOG_P01.replace("(at pkg2 apt2)", "(at pkg2 city1)"),
            "object 'city1' of type 'city' does not fit predicate 'at'",
        ),
        (LOG.replace(":typing", ""), LOG_P01, "missing requirement :typing"),
    ],
)
def test_semantic_errors_are_named(domain: str, problem: str, message: str) -> None:
    """Undeclared names, wrong arities, wrong types and missing requirements are named.

    Missing requirements are refused in strict mode only (by default they are warnings, as
    VAL and Fast Downward accept them: see test_missing_requirement_is_a_warning).
    """
    with pytest.raises(PDDLSemanticError) as info:
        parse_task(domain, problem, strict=True)
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("domain", "problem", "requirement"),
    [
        (LIGHTS.replace(":negative-preconditions ", ""), LIGHTS_P01, ":negative-preconditions"),
        (LIGHTS.replace(" :equality", ""), LIGHTS_P01, ":equality"),
        (LOG.replace(":typing", ""), LOG_P01, ":typing"),
    ],
)
def test_missing_requirement_is_a_warning(domain: str, problem: str, requirement: str) -> None:
    """By default a feature used without its requirement is accepted and named in warnings."""
    task = parse_task(domain, problem)
    assert any(requirement in w for w in task.warnings)
    assert any(requirement in w for w in task.domain.warnings)


def test_disjunctive_precondition_is_supported() -> None:
    """An (or ...) precondition is read as a ground condition (issue 8 coverage; nsplan
    refused it before)."""
    domain = BW_DOMAIN.replace(
        ":requirements :strips", ":requirements :strips :disjunctive-preconditions"
    ).replace(":precondition (holding ?x)", ":precondition (or (holding ?x) (clear ?x))")
    task = parse_task(domain, BW_P01)
    assert task.schemas["put-down"].condition is not None


def test_numeric_condition_is_unsupported_with_a_clear_message() -> None:
    """A numeric precondition is refused by name, not mis-handled."""
    domain = BW_DOMAIN.replace(
        ":requirements :strips", ":requirements :strips :numeric-fluents"
    ).replace(":precondition (holding ?x)", ":precondition (> (total-cost) 1)")
    with pytest.raises(UnsupportedPDDLError, match="numeric conditions"):
        parse_task(domain, BW_P01)


def test_missing_file_is_named(tmp_path: Path) -> None:
    """A file that does not exist is reported with its path."""
    with pytest.raises(PDDLSemanticError, match="nope.pddl: file not found"):
        load_task(tmp_path / "nope.pddl", DATA / "blocksworld" / "p01.pddl")


def test_names_are_case_insensitive() -> None:
    """PDDL is case-insensitive: upper-case names read as their lower-case form."""
    task = parse_task(BW_DOMAIN.upper().replace("?X", "?x").replace("?Y", "?y"), BW_P01.upper())
    assert task.name == "blocks-4-0"
    assert ("on", ("c", "a")) in task.init
    assert "pick-up" in task.schemas


def test_typed_objects_and_hierarchy() -> None:
    """Objects keep their declared types; subtypes belong to their supertypes."""
    task = parse_task(LOG, LOG_P01)
    assert task.objects["truck1"] == "truck"
    assert task.is_of_type("truck1", ["vehicle"]) and task.is_of_type("truck1", ["physobj"])
    assert not task.is_of_type("truck1", ["package"])
    assert set(task.objects_of_type["place"]) == {"apt1", "apt2", "pos1", "pos2"}


def test_syntax_error_after_the_init_is_located() -> None:
    """An error in the goal is reported at its line and column even though the (already
    lifted) init was dropped from the parse tree to save memory."""
    problem = (
        "(define (problem p) (:domain blocks)\n"
        "  (:objects a b) (:init (clear a) (clear b) (handempty))\n"
        "  (:goal (forall (?x -) (clear ?x))))\n"
    )
    domain = BW_DOMAIN.replace(":requirements :strips", ":requirements :strips :adl")
    with pytest.raises(PDDLSyntaxError) as info:
        parse_task(domain, problem)
    assert (info.value.line, info.value.column) == (3, 23)


def test_unbalanced_problem_reports_line_and_column() -> None:
    """A problem with one ')' too many names the token after the end."""
    with pytest.raises(PDDLSyntaxError) as info:
        parse_task(BW_DOMAIN, BW_P01 + ")\n")
    assert info.value.line is not None and "unexpected ')'" in str(info.value)


def test_dash_glued_to_a_type_is_read_as_a_type() -> None:
    """`?c -compressor` (IPC fridge) reads as `?c - compressor`, as VAL reads it."""
    domain = LOG.replace("(in ?pkg - package ?veh - vehicle)", "(in ?pkg -package ?veh - vehicle)")
    assert domain != LOG
    assert parse_task(domain, LOG_P01).predicates["in"] == (("package",), ("vehicle",))
