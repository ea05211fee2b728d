"""The reference reader: the ``pddl`` library's lark parser, for differential tests only.

nsplan's own reader (``nsplan.pddl.sexpr`` with the lifters) is what ``load_task`` uses. This
module reads the same files through the library instead: its parser builds its objects and
its printer writes them back as PDDL, which nsplan's lifter then reads. Two tokenizers and
parsers (lark's grammar and nsplan's s-expression reader) thus feed one lifter, and a test
checks that every fixture and a sample of the corpus give identical tasks. The library is
slow (about 2.5 s per MB) and covers less; that is why it is not the main reader.
"""

from __future__ import annotations

from pathlib import Path

from nsplan.model.task import Task
from nsplan.pddl import parse_domain, parse_problem
from nsplan.pddl.files import read_text
from nsplan.pddl.reader import parse_domain_text, parse_problem_text

__all__ = ["load_task_reference", "parse_task_reference"]


def parse_task_reference(
    domain_text: str,
    problem_text: str,
    domain_source: str | Path | None = None,
    problem_source: str | Path | None = None,
) -> Task:
    """Parse a domain and a problem through the ``pddl`` library, then lift them.

    The task's ``domain_pddl`` is set to the original text (not the library's rendering) so
    that tasks compare equal when the readers agree.
    """
    lib_domain = parse_domain_text(domain_text, domain_source)
    lib_problem = parse_problem_text(problem_text, problem_source)
    domain = parse_domain(str(lib_domain), domain_source)
    from dataclasses import replace

    domain = replace(domain, domain_pddl=domain_text)
    return parse_problem(domain, str(lib_problem), problem_source)


def load_task_reference(domain_path: str | Path, problem_path: str | Path) -> Task:
    """Read a domain and a problem file through the reference reader."""
    return parse_task_reference(
        read_text(domain_path), read_text(problem_path), str(domain_path), str(problem_path)
    )
