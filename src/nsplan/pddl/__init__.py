"""Read and write PDDL: parse a domain once, then read problems against it into ``Task``s.

nsplan reads PDDL with its own small reader (``sexpr``: tokenizer and s-expression parser;
``lift_domain``/``lift_problem``: the checks and the lifting into model values). The ``pddl``
library is kept as the reference reader of the differential tests (``tests/pddl_reference.py``).
"""

from __future__ import annotations

from pathlib import Path

from nsplan.model.domain import Domain
from nsplan.model.task import Task
from nsplan.pddl.files import read_text
from nsplan.pddl.lift_domain import lift_domain
from nsplan.pddl.lift_problem import lift_problem
from nsplan.pddl.sexpr import parse_sexpr
from nsplan.pddl.writer import render_problem, write_problem

__all__ = [
    "Domain",
    "load_domain",
    "load_problem",
    "load_task",
    "parse_domain",
    "parse_problem",
    "parse_task",
    "read_text",
    "render_problem",
    "write_problem",
]


def parse_domain(text: str, source: str | Path | None = None, strict: bool = False) -> Domain:
    """Parse and check a domain given as text.

    Raises ``PDDLSyntaxError`` (with line and column), ``PDDLSemanticError`` or
    ``UnsupportedPDDLError``. With ``strict=False`` a feature used without its requirement is
    accepted and named in ``Domain.warnings`` (as VAL and Fast Downward accept it).
    """
    root, src = parse_sexpr(text, source, "domain file")
    return lift_domain(root, src, strict)


def load_domain(path: str | Path, strict: bool = False) -> Domain:
    """Read, parse and check a domain file."""
    return parse_domain(read_text(path), str(path), strict)


def parse_problem(
    domain: Domain, text: str, source: str | Path | None = None, strict: bool = False
) -> Task:
    """Parse and check a problem given as text against an already parsed ``domain``.

    Cheap: the domain is not read again, so checking many candidate problems against one
    domain costs one problem parse each. Raises the same typed errors as ``parse_domain``.
    """
    root, src = parse_sexpr(text, source, "problem file")
    return lift_problem(domain, root, src, strict)


def load_problem(domain: Domain, path: str | Path, strict: bool = False) -> Task:
    """Read, parse and check a problem file against ``domain``."""
    return parse_problem(domain, read_text(path), str(path), strict)


def parse_task(
    domain_text: str,
    problem_text: str,
    domain_source: str | Path | None = None,
    problem_source: str | Path | None = None,
    strict: bool = False,
) -> Task:
    """Parse and check a domain and a problem given as texts."""
    domain = parse_domain(domain_text, domain_source, strict)
    return parse_problem(domain, problem_text, problem_source, strict)


def load_task(domain_path: str | Path, problem_path: str | Path, strict: bool = False) -> Task:
    """Read, parse and check a domain file and a problem file."""
    return parse_task(
        read_text(domain_path), read_text(problem_path), str(domain_path), str(problem_path), strict
    )
