"""Issue 8, correctness: costs as VAL counts them, determinism, and errors that never escape."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.errors import PDDLSemanticError, UnsupportedPDDLError
from nsplan.model import Plan, validate
from nsplan.pddl import load_task
from support import DATA

CASES = DATA / "correctness"
SRC = Path(__file__).resolve().parents[2] / "src"


def test_action_without_increase_costs_zero_in_an_action_costs_domain() -> None:
    """With :action-costs, an action without (increase (total-cost) ...) costs 0 (VAL, FD)."""
    task = load_task(CASES / "costs-domain.pddl", CASES / "costs-problem.pddl")
    report = validate(task, Plan.of(["(free)", "(paid)"]))
    assert report.valid and report.cost == 5


def test_duplicate_action_is_an_error_naming_both() -> None:
    """Two actions with one name are refused, naming the lines of both declarations."""
    with pytest.raises(PDDLSemanticError, match=r"action 'a' is declared twice.*line 4.*line 5"):
        load_task(CASES / "dup-action-domain.pddl", CASES / "dup-problem.pddl")


def test_duplicate_predicate_is_an_error() -> None:
    """A predicate declared twice (here with another arity) is refused."""
    with pytest.raises(PDDLSemanticError, match="predicate 'p' is declared twice"):
        load_task(CASES / "dup-predicate-domain.pddl", CASES / "dup-problem.pddl")


@pytest.mark.parametrize(
    ("problem", "message"),
    [
        ("(define (problem x) (:domain dup) (:objects o o) (:init) (:goal (p)))", "object 'o'"),
        (
            "(define (problem x) (:domain dup) (:objects o - t o - t) (:init) (:goal (p)))",
            "object 'o'",
        ),
    ],
)
def test_duplicate_object_is_an_error(problem: str, message: str) -> None:
    """An object listed twice in :objects is refused."""
    from nsplan.pddl import parse_task

    domain = (CASES / "no-precondition-domain.pddl").read_text()
    if "- t" in problem:
        domain = domain.replace(":strips)", ":strips :typing) (:types t)")
    with pytest.raises(PDDLSemanticError, match=f"{message} is declared twice"):
        parse_task(domain, problem)


def test_duplicate_type_is_an_error() -> None:
    """A type listed twice in :types is refused."""
    from nsplan.pddl import parse_task

    domain = (CASES / "no-precondition-domain.pddl").read_text()
    domain = domain.replace(":strips)", ":strips :typing) (:types t u t)")
    with pytest.raises(PDDLSemanticError, match="type 't' is declared twice"):
        parse_task(domain, (CASES / "dup-problem.pddl").read_text())


def test_first_error_in_file_order_is_reported() -> None:
    """Of several unsupported actions, the first in the file is the one named."""
    with pytest.raises(UnsupportedPDDLError, match="'zeta'"):
        load_task(CASES / "two-errors-domain.pddl", CASES / "dup-problem.pddl")


def test_undeclared_constant_is_a_semantic_error() -> None:
    """A constant used but not declared (IPC tyreworld's wrench) is a PDDLSemanticError."""
    with pytest.raises(PDDLSemanticError, match="undeclared constant 'wrench'"):
        load_task(CASES / "undeclared-constant-domain.pddl", CASES / "dup-problem.pddl")


@pytest.mark.parametrize("name", ["no-precondition", "empty-precondition"])
def test_missing_or_empty_precondition_is_empty(name: str) -> None:
    """An action without :precondition, or with `()`, is always applicable."""
    task = load_task(CASES / f"{name}-domain.pddl", CASES / "dup-problem.pddl")
    assert validate(task, Plan.of(["(a)"])).valid


def test_parse_error_leaves_tracebacklimit_alone() -> None:
    """A caught PDDL error does not change sys.tracebacklimit for the rest of the process."""
    before = getattr(sys, "tracebacklimit", None)
    with pytest.raises(PDDLSemanticError):
        load_task(CASES / "undeclared-constant-domain.pddl", CASES / "dup-problem.pddl")
    assert getattr(sys, "tracebacklimit", None) == before


@pytest.mark.parametrize(
    ("domain", "problem", "plan"),
    [
        ("dup-action-domain.pddl", "dup-problem.pddl", "dup.plan"),
        ("dup-predicate-domain.pddl", "dup-problem.pddl", "dup.plan"),
        ("two-errors-domain.pddl", "dup-problem.pddl", "dup.plan"),
        ("costs-domain.pddl", "costs-problem.pddl", "costs.plan"),
    ],
)
def test_validate_output_does_not_depend_on_hash_seed(domain: str, problem: str, plan: str) -> None:
    """`nsplan validate` prints the same bytes and exit code under several PYTHONHASHSEEDs."""
    results = set()
    for seed in ("0", "1", "3", "42"):
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=str(SRC))
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "nsplan",
                "validate",
                "--json",
                *(str(CASES / f) for f in (domain, problem, plan)),
            ],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
        results.add((proc.returncode, proc.stdout, proc.stderr))
    assert len(results) == 1, results
    code = next(iter(results))[0]
    assert code == (0 if domain.startswith("costs") else 2)


def test_reference_reader_leaves_tracebacklimit_alone() -> None:
    """The pddl library sets sys.tracebacklimit on a parse error; the reference reader undoes it."""
    from nsplan.errors import PDDLError
    from pddl_reference import load_task_reference

    before = (hasattr(sys, "tracebacklimit"), getattr(sys, "tracebacklimit", None))
    with pytest.raises(PDDLError):
        load_task_reference(CASES / "undeclared-constant-domain.pddl", CASES / "dup-problem.pddl")
    assert (hasattr(sys, "tracebacklimit"), getattr(sys, "tracebacklimit", None)) == before


def test_unsupported_section_after_a_bad_action_is_reported_second() -> None:
    """A :derived section after an action with an unsupported effect: the action is named."""
    from nsplan.pddl import parse_domain

    text = (CASES / "two-errors-domain.pddl").read_text().rstrip()[:-1]
    text += "\n  (:derived (q) (p)))\n"
    with pytest.raises(UnsupportedPDDLError, match="'zeta'"):
        parse_domain(text)
