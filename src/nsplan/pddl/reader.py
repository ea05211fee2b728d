"""Parse PDDL text with the ``pddl`` library (the reference reader), with nsplan's typed errors.

nsplan's own reader is ``nsplan.pddl.sexpr``; this module serves ``nsplan.pddl.reference``
(differential tests).

The library reports syntax errors through lark exceptions and semantic ones through its own
exception classes (sometimes wrapped in lark's ``VisitError``); callers of nsplan see only
``PDDLSyntaxError`` (with line and column) or ``PDDLSemanticError``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import lark
from pddl.core import Domain, Problem
from pddl.exceptions import PDDLMissingRequirementError, PDDLParsingError, PDDLValidationError
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from nsplan.errors import PDDLSemanticError, PDDLSyntaxError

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
