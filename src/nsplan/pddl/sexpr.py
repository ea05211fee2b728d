"""Tokenize PDDL text and parse it into s-expressions, fast, keeping where every list starts.

This is nsplan's own reader for PDDL (the ``pddl`` library is kept as the reference reader in
``nsplan.pddl.reference``): the library's lark grammar took about 0.1 s for a 17-block problem
and 2.5 s per MB. PDDL's concrete syntax is only parentheses and words, so one regular
expression finds the tokens and a loop with a stack builds the nested lists; the checks that
a grammar would do (which keyword may come where) are done by the lifter, which knows what
it expected and says so.

Positions are kept cheaply: each list remembers the index of its opening token. Only when an
error is reported is the text scanned again to turn a token index into a line and column.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TypeAlias

from nsplan.errors import PDDLSyntaxError

# A comment, or a parenthesis, or a word (anything up to whitespace, a parenthesis or ';').
_TOKEN = re.compile(r";[^\n]*|([()]|[^\s();]+)")
_ASCII_LOWER = str.maketrans("ABCDEFGHIJKLMNOPQRSTUVWXYZ", "abcdefghijklmnopqrstuvwxyz")


class SList(list["Node"]):
    """A parenthesised list; ``tok`` is the index of its ``(`` among the text's tokens."""

    __slots__ = ("tok",)
    tok: int


Node: TypeAlias = "str | SList"


class Source:
    """The text being read, its name, and the mapping from token indices to line/column."""

    __slots__ = ("text", "original", "name", "_offsets")

    def __init__(self, text: str, name: str | Path | None, original: str | None = None) -> None:
        self.text = text  # lower-cased: positions are the same as in ``original``
        self.original = original
        self.name = str(name) if name is not None else None
        self._offsets: list[int] | None = None

    def position(self, tok: int) -> tuple[int, int]:
        """Return the 1-based line and column of token number ``tok`` (end of text if past)."""
        if self._offsets is None:
            self._offsets = [m.start(1) for m in _TOKEN.finditer(self.text) if m.group(1)]
        if tok < len(self._offsets):
            offset = self._offsets[tok]
        else:
            offset = len(self.text.rstrip())
        line = self.text.count("\n", 0, offset) + 1
        column = offset - (self.text.rfind("\n", 0, offset) + 1) + 1
        return line, column

    def syntax_error(
        self, message: str, tok: int, expected: tuple[str, ...] = ()
    ) -> PDDLSyntaxError:
        """Build a syntax error at token ``tok``."""
        line, column = self.position(tok)
        return PDDLSyntaxError(message, self.name, line, column, tuple(sorted(expected)))

    def child_token(self, node: SList, index: int) -> int:
        """Return the token index where child ``index`` of ``node`` starts (for messages)."""
        tokens = [m.group(1) for m in _TOKEN.finditer(self.text) if m.group(1)]
        i, child, depth = node.tok + 1, 0, 0
        while i < len(tokens):
            if depth == 0 and child == index:
                return i
            t = tokens[i]
            if t == "(":
                depth += 1
            elif t == ")":
                if depth == 0:
                    return i
                depth -= 1
            if depth == 0:
                child += 1
            i += 1
        return i


def parse_sexpr(
    text: str, name: str | Path | None = None, what: str = "file"
) -> tuple[SList, Source]:
    """Parse one PDDL text into its single top-level list, and the source for positions.

    PDDL is case-insensitive: the text is lower-cased (ASCII only, so that positions stay
    where they were) and every name in the result is lower-case. Raises ``PDDLSyntaxError``
    with line and column for unbalanced parentheses, an empty text or text after the end.
    """
    lowered = text.lower() if text.isascii() else text.translate(_ASCII_LOWER)
    src = Source(lowered, name, text)
    tokens = [t for t in _TOKEN.findall(lowered) if t]
    if not tokens:
        raise PDDLSyntaxError(f"empty {what}", src.name, 1, 1, ("'('",))
    if tokens[0] != "(":
        raise src.syntax_error(f"unexpected {tokens[0]!r}", 0, ("'('",))
    intern: dict[str, str] = {}
    stack: list[SList] = []
    root = SList()
    root.tok = 0
    cur = root
    for i in range(1, len(tokens)):
        t = tokens[i]
        if t == "(":
            new = SList()
            new.tok = i
            cur.append(new)
            stack.append(cur)
            cur = new
        elif t == ")":
            if not stack:
                if i + 1 < len(tokens):
                    raise src.syntax_error(f"unexpected {tokens[i + 1]!r}", i + 1, ("end of text",))
                return root, src
            cur = stack.pop()
        else:
            cur.append(intern.setdefault(t, t))
    raise src.syntax_error("unexpected end of text", len(tokens), ("')'",))
