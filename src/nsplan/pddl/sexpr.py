"""Tokenize PDDL text and parse it into s-expressions (nested lists of lower-case words), fast.

This is nsplan's own reader for PDDL (the ``pddl`` library is kept as the tests' reference
reader, ``tests/pddl_reference.py``): the library's lark grammar took about 0.1 s for a
17-block problem and 2.5 s per MB. PDDL's concrete syntax is only parentheses and words, so
one regular expression finds the tokens; the checks that a grammar would do (which keyword
may come where) are done by the lifters, which know what they expected and say so.

Speed: a Python loop over tokens costs about a microsecond each, too slow for 50 MB problems.
So the token list is joined into JSON text (``(`` -> ``[``, words quoted) and ``json.loads``
builds the nested lists in C. Texts with a ``"`` or ``\\`` in a word (never in real PDDL) take
the plain loop instead. Lists carry no positions: an error finds its node's position by
walking the tree to it (by identity) and counting tokens, which costs time only on errors.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, TypeAlias

from nsplan.errors import PDDLSyntaxError

__all__ = ["Node", "SList", "Source", "parse_sexpr"]

# A comment, or a parenthesis, or a word (anything up to whitespace, a parenthesis or ';'; a
# '?' inside a word starts a new one: VAL and Fast Downward read `(aircraft?a)` as
# `(aircraft ?a)`).
_TOKEN = re.compile(r";[^\n]*|([()]|[^\s();][^\s();?]*)")
_COMMENT = re.compile(r";[^\n]*")
_CHUNK = 1 << 20
_ASCII_LOWER = str.maketrans("ABCDEFGHIJKLMNOPQRSTUVWXYZ", "abcdefghijklmnopqrstuvwxyz")

#: A parenthesised list of nodes (a plain ``list``, so that ``json.loads`` can build it).
SList: TypeAlias = list[Any]
#: A word (``str``) or a list.
Node: TypeAlias = "str | SList"


class Source:
    """The text being read, its name, its tree, and token positions for error messages."""

    __slots__ = ("text", "original", "name", "root", "consumed", "_offsets")

    def __init__(self, text: str, name: str | Path | None, original: str | None = None) -> None:
        self.text = text  # lower-cased: positions are the same as in ``original``
        self.original = original
        self.name = str(name) if name is not None else None
        self.root: SList = []
        # Lists whose children a lifter has already used and dropped (to free memory), by id,
        # with the number of tokens they held: positions after them stay right.
        self.consumed: dict[int, tuple[SList, int]] = {}  # id -> (list, children kept)
        self._offsets: list[int] | None = None

    def position(self, tok: int) -> tuple[int, int]:
        """Return the 1-based line and column of token number ``tok`` (end of text if past)."""
        if self._offsets is None:
            self._offsets = [m.start(1) for m in _TOKEN.finditer(self.text) if m.group(1)]
        offset = self._offsets[tok] if tok < len(self._offsets) else len(self.text.rstrip())
        line = self.text.count("\n", 0, offset) + 1
        column = offset - (self.text.rfind("\n", 0, offset) + 1) + 1
        return line, column

    def syntax_error(
        self, message: str, tok: int, expected: tuple[str, ...] = ()
    ) -> PDDLSyntaxError:
        """Build a syntax error at token ``tok``."""
        line, column = self.position(tok)
        return PDDLSyntaxError(message, self.name, line, column, tuple(sorted(expected)))

    def token_of(self, node: SList) -> int:
        """Return the index of ``node``'s opening parenthesis among the tokens."""
        return self.child_token(node, -1)

    def child_token(self, node: SList, index: int) -> int:
        """Return the token index where child ``index`` of ``node`` starts (-1: the list).

        Walks the tree from the root, counting tokens, until it meets ``node`` itself.
        """
        count = 0
        opened: dict[int, int] = {}
        stack: list[tuple[SList, int]] = [(self.root, 0)]
        while stack:
            lst, i = stack.pop()
            if i == 0:
                if lst is node and index < 0:
                    return count
                opened[id(lst)] = count
                count += 1  # '('
            if lst is node and i == index:
                return count
            if i < len(lst):
                stack.append((lst, i + 1))
                child = lst[i]
                if isinstance(child, list):
                    stack.append((child, 0))
                else:
                    count += 1
            else:
                dropped = self.consumed.get(id(lst))
                if dropped is not None and dropped[0] is lst:
                    count = self._closing(opened[id(lst)])
                if lst is node:
                    return count  # past the last child: the ')'
                count += 1  # ')'
        return count

    def consume(self, node: SList, keep: int) -> None:
        """Drop ``node``'s children from ``keep`` on (already lifted, to free memory).

        Positions after it stay right: on an error, ``child_token`` finds the list's closing
        parenthesis in the text instead of counting the dropped children.
        """
        self.consumed[id(node)] = (node, keep)
        del node[keep:]

    def _closing(self, open_tok: int) -> int:
        """Return the index of the token closing the ``(`` at ``open_tok`` (error path only)."""
        tokens = [m.group(1) for m in _TOKEN.finditer(self.text) if m.group(1)]
        depth = 0
        for i in range(open_tok, len(tokens)):
            if tokens[i] == "(":
                depth += 1
            elif tokens[i] == ")":
                depth -= 1
                if depth == 0:
                    return i
        return len(tokens)


def parse_sexpr(
    text: str, name: str | Path | None = None, what: str = "file"
) -> tuple[SList, Source]:
    """Parse one PDDL text into its single top-level list, and the source for positions.

    PDDL is case-insensitive: the text is lower-cased (ASCII only, so that positions stay
    where they were) and every name in the result is lower-case. A UTF-8 byte-order mark
    at the start is dropped (editors on Windows write one; VAL and Fast Downward read past
    it). Raises ``PDDLSyntaxError`` with line and column for unbalanced parentheses, an
    empty text or text after the end.
    """
    if text.startswith("\ufeff"):
        text = text[1:]
    lowered = text.lower() if text.isascii() else text.translate(_ASCII_LOWER)
    src = Source(lowered, name, text)
    root = _fast_build(lowered)
    if root is None:
        tokens = [t for t in _TOKEN.findall(lowered) if t]
        if not tokens:
            raise PDDLSyntaxError(f"empty {what}", src.name, 1, 1, ("'('",))
        if tokens[0] != "(":
            raise src.syntax_error(f"unexpected {tokens[0]!r}", 0, ("'('",))
        end = _matching(tokens)
        if end is None:
            # A ')' is missing somewhere. Where a section keyword opens inside another
            # section, that is where the ')' was missing: say so there, not at the end.
            misplaced = _misplaced_section(tokens)
            if misplaced is not None:
                raise src.syntax_error("unexpected '('", misplaced, ("')'",))
            raise src.syntax_error("unexpected end of text", len(tokens), ("')'",))
        if end + 1 < len(tokens):
            raise src.syntax_error(f"unexpected {tokens[end + 1]!r}", end + 1, ("end of text",))
        root = _slow_build(tokens)
    src.root = root
    return root, src


def _fast_build(text: str) -> SList | None:
    """Build the tree through ``json.loads``; None if the text needs the careful path.

    The text is split into words with ``str.split`` (parentheses padded with spaces) one
    chunk at a time, so that no token list of the whole text is ever held, and the words
    are joined into JSON text. Everything per token runs in C.
    """
    if ";" in text:
        text = _COMMENT.sub("", text)
    if '"' in text or "\\" in text or text.count("(") != text.count(")"):
        return None
    pieces: list[str] = []
    start = 0
    while start < len(text):
        stop = text.find("(", start + _CHUNK) if len(text) - start > _CHUNK else -1
        stop = len(text) if stop < 0 else stop
        chunk = text[start:stop].replace("(", " ( ").replace(")", " ) ")
        if "?" in chunk:
            chunk = chunk.replace("?", " ?")  # `aircraft?a` is two words, as in _TOKEN
        words = chunk.split()
        if words:
            pieces.append('","'.join(words))
        start = stop
    body = '"' + '","'.join(pieces) + '"'
    del pieces
    body = body.replace('"(",', "[").replace(',")"', "]").replace('"("', "[").replace('")"', "]")
    try:
        result = json.loads(body)
    except ValueError:  # two top-level lists, ')' before its '(', a word outside: be careful
        return None
    return result if isinstance(result, list) else None


def _matching(tokens: list[str]) -> int | None:
    """Return the index of the ``)`` closing the first token, or None if it never closes."""
    depth = 0
    for i, t in enumerate(tokens):
        if t == "(":
            depth += 1
        elif t == ")":
            depth -= 1
            if depth == 0:
                return i
    return None


#: Keywords that open a section of ``(define ...)``: they belong at depth 1 only.
_SECTIONS = frozenset(
    ":" + k
    for k in (
        "domain requirements types constants predicates functions action durative-action "
        "derived objects init goal metric constraints"
    ).split()
)


def _misplaced_section(tokens: list[str]) -> int | None:
    """Return the index of the first ``(`` opening a section keyword below depth 1."""
    depth = 0
    for i, t in enumerate(tokens):
        if t == "(":
            if depth > 1 and i + 1 < len(tokens) and tokens[i + 1] in _SECTIONS:
                return i
            depth += 1
        elif t == ")":
            depth -= 1
    return None


def _slow_build(tokens: list[str]) -> SList:
    """Build the nested lists of a token list whose first list closes at its end."""
    stack: list[SList] = []
    cur: SList = []
    for t in tokens[1:-1]:
        if t == "(":
            new: SList = []
            cur.append(new)
            stack.append(cur)
            cur = new
        elif t == ")":
            cur = stack.pop()
        else:
            cur.append(t)
    return cur
