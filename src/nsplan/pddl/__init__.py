"""Read and write PDDL: parse with the ``pddl`` library, check, and lift into a ``Task``."""

from __future__ import annotations

from pathlib import Path

from nsplan.model.task import Task
from nsplan.pddl.lift import lift_task
from nsplan.pddl.reader import parse_domain_text, parse_problem_text, read_text
from nsplan.pddl.writer import write_problem

__all__ = ["load_task", "parse_task", "write_problem", "read_text"]


def parse_task(
    domain_text: str,
    problem_text: str,
    domain_source: str | Path | None = None,
    problem_source: str | Path | None = None,
) -> Task:
    """Parse and check a domain and a problem given as texts."""
    domain = parse_domain_text(domain_text, domain_source)
    problem = parse_problem_text(problem_text, problem_source)
    return lift_task(domain, problem, domain_text, domain_source, problem_source)


def load_task(domain_path: str | Path, problem_path: str | Path) -> Task:
    """Read, parse and check a domain file and a problem file."""
    return parse_task(
        read_text(domain_path), read_text(problem_path), str(domain_path), str(problem_path)
    )
