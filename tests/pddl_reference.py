"""The reference reader: the ``pddl`` library's lark parser, for differential tests only.

nsplan's own reader (``nsplan.pddl.sexpr`` with the lifters) is what ``load_task`` uses. This
module reads the same files through the library instead: its parser builds its objects and
its printer writes them back as PDDL, which nsplan's lifter then reads. Two tokenizers and
parsers (lark's grammar and nsplan's s-expression reader) thus feed one lifter, and a test
checks that every fixture and a sample of the corpus give identical tasks. The library is
slow (about 2.5 s per MB) and covers less; that is why it is not the main reader, and why it
lives with the tests (the ``pddl`` library is a test dependency, not a run-time one).

It sits at the top of ``tests/`` rather than in ``tests/pddl/``: a module there would be
imported as ``pddl.<name>`` and shadowed by the library itself.

The library reports syntax errors through lark exceptions and semantic ones through its own
exception classes (sometimes wrapped in lark's ``VisitError``); callers see only nsplan's
``PDDLSyntaxError`` (with line and column) or ``PDDLSemanticError``.
"""

from __future__ import annotations

import re
import sys
from dataclasses import replace
from pathlib import Path

import lark
from pddl.core import Domain, Problem
from pddl.exceptions import PDDLMissingRequirementError, PDDLParsingError, PDDLValidationError
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from nsplan.errors import PDDLSemanticError, PDDLSyntaxError
from nsplan.model import Task
from nsplan.pddl import parse_domain, parse_problem
from nsplan.pddl.files import read_text

__all__ = [
    "load_task_reference",
    "parse_domain_text",
    "parse_problem_text",
    "parse_task_reference",
]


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
    domain = replace(domain, domain_pddl=domain_text)
    return parse_problem(domain, str(lib_problem), problem_source)


def load_task_reference(domain_path: str | Path, problem_path: str | Path) -> Task:
    """Read a domain and a problem file through the reference reader."""
    return parse_task_reference(
        read_text(domain_path), read_text(problem_path), str(domain_path), str(problem_path)
    )


_ASCII_LOWER = str.maketrans("ABCDEFGHIJKLMNOPQRSTUVWXYZ", "abcdefghijklmnopqrstuvwxyz")

# lark's terminal names, turned into what a PDDL author recognises.
_TERMINAL_WORDS = {
    "LPAR": "'('",
    "RPAR": "')'",
    "NAME": "a name",
    "VARIABLE": "a variable (?x)",
    "$END": "end of text",
}


def parse_domain_text(text: str, source: str | Path | None = None) -> Domain:
    """Parse domain PDDL text into the library's ``Domain``."""
    return _parse(DomainParser(), text, source, "domain")


def parse_problem_text(text: str, source: str | Path | None = None) -> Problem:
    """Parse problem PDDL text into the library's ``Problem``."""
    return _parse(ProblemParser(), text, source, "problem")


def _parse(parser: object, text: str, source: str | Path | None, what: str) -> object:
    # PDDL is case-insensitive but the library's grammar wants lower-case keywords; ASCII-only
    # lowering keeps every line and column where it was.
    text = text.translate(_ASCII_LOWER)
    if not text.strip():
        raise PDDLSyntaxError(f"empty {what} file", source, 1, 1, ("(define ...)",))
    # The library sets sys.tracebacklimit = 0 when it raises; put it back whatever happens
    # (STYLE.md: no interpreter tweaks), so that no later traceback is silently cut.
    had_limit = hasattr(sys, "tracebacklimit")
    limit = getattr(sys, "tracebacklimit", None)
    try:
        return parser(text)  # type: ignore[operator]
    except lark.exceptions.VisitError as exc:
        raise _semantic(exc.orig_exc, source, what) from exc
    except lark.exceptions.UnexpectedInput as exc:
        raise _syntax(exc, text, source) from exc
    except (PDDLParsingError, PDDLValidationError, ValueError, KeyError, RuntimeError) as exc:
        raise _semantic(exc, source, what) from exc
    except lark.exceptions.LarkError as exc:  # e.g. ParseError "Constant 'wrench' not defined"
        raise _semantic(exc, source, what) from exc
    finally:
        if had_limit:
            sys.tracebacklimit = limit
        elif hasattr(sys, "tracebacklimit"):
            del sys.tracebacklimit


def _syntax(
    exc: lark.exceptions.UnexpectedInput, text: str, source: str | Path | None
) -> Exception:
    expected: set[str] = set()
    if isinstance(exc, lark.exceptions.UnexpectedToken):
        expected = set(exc.expected)
        token = exc.token
        found = "end of text" if token.type == "$END" else f"{str(token)!r}"
        message = f"unexpected {found}"
    elif isinstance(exc, lark.exceptions.UnexpectedCharacters):
        expected = set(exc.allowed or ())
        pos = exc.pos_in_stream
        message = (
            f"unexpected character {text[pos]!r}"
            if pos is not None and pos < len(text)
            else "unexpected character"
        )
    else:
        message = "unexpected end of text"
    words = tuple(sorted(_TERMINAL_WORDS.get(e, _keyword(e)) for e in expected))
    line = getattr(exc, "line", None)
    column = getattr(exc, "column", None)
    if line is None or line < 1:  # lark reports -1 at end of input
        line = text.count("\n") + 1
        column = len(text) - text.rfind("\n")
    return PDDLSyntaxError(message, source, line, column, words)


def _keyword(terminal: str) -> str:
    # lark names keyword terminals after the keyword, e.g. PARAMETERS -> ':parameters'.
    word = terminal.lower().replace("_", "-")
    return f"':{word}'" if re.fullmatch(r"[a-z-]+", word) else terminal


def _semantic(exc: BaseException, source: str | Path | None, what: str) -> Exception:
    if isinstance(exc, PDDLMissingRequirementError):
        req = str(exc.requirement).strip()
        req = req if req.startswith(":") else f":{req}"
        return PDDLSemanticError(f"missing requirement {req} in the {what}", source)
    if isinstance(exc, lark.exceptions.UnexpectedInput):
        return PDDLSemanticError(f"invalid {what}: {exc}", source)
    message = str(exc).strip() or type(exc).__name__
    return PDDLSemanticError(f"invalid {what}: {message}", source)
