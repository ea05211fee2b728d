"""What the domain and problem lifters share: typed lists, requirement checks, formulas.

Requirements: VAL and Fast Downward accept a domain that uses a feature without declaring its
requirement (many IPC domains forget ``:equality`` or ``:typing``), so by default nsplan
accepts it too and records a warning; ``strict=True`` refuses it as before with a
``PDDLSemanticError``. Which requirement covers what (``:adl`` covers most) follows the PDDL
1.2/2.1 definitions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from nsplan.errors import PDDLSemanticError, UnsupportedPDDLError
from nsplan.model.formula import AtomTemplate, Formula, Parameter
from nsplan.pddl.sexpr import Node, SList, Source

#: Requirement -> the requirements that also grant it.
_GRANTED_BY: dict[str, frozenset[str]] = {
    ":typing": frozenset({":typing", ":adl"}),
    ":negative-preconditions": frozenset({":negative-preconditions", ":adl"}),
    ":equality": frozenset({":equality", ":adl"}),
    ":disjunctive-preconditions": frozenset({":disjunctive-preconditions", ":adl"}),
    ":existential-preconditions": frozenset(
        {":existential-preconditions", ":quantified-preconditions", ":adl"}
    ),
    ":universal-preconditions": frozenset(
        {":universal-preconditions", ":quantified-preconditions", ":adl"}
    ),
    ":conditional-effects": frozenset({":conditional-effects", ":adl"}),
    ":action-costs": frozenset({":action-costs", ":numeric-fluents", ":fluents"}),
    ":derived-predicates": frozenset({":derived-predicates"}),
}

KNOWN_REQUIREMENTS = frozenset(
    {
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":disjunctive-preconditions",
        ":equality",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":conditional-effects",
        ":fluents",
        ":numeric-fluents",
        ":object-fluents",
        ":adl",
        ":durative-actions",
        ":duration-inequalities",
        ":continuous-effects",
        ":derived-predicates",
        ":timed-initial-literals",
        ":preferences",
        ":constraints",
        ":action-costs",
        ":non-deterministic",
    }
)


@dataclass
class Checker:
    """Error and warning helper bound to one source text."""

    src: Source
    requirements: frozenset[str]
    strict: bool
    warnings: list[str] = field(default_factory=list)

    def semantic(self, message: str) -> PDDLSemanticError:
        """Build a semantic error naming the source."""
        return PDDLSemanticError(message, self.src.name)

    def unsupported(self, message: str) -> UnsupportedPDDLError:
        """Build an unsupported-feature error naming the source."""
        return UnsupportedPDDLError(message, self.src.name)

    def require(self, req: str, what: str) -> None:
        """Check that ``req`` is declared; warn (or refuse when strict) if it is not."""
        if self.requirements & _GRANTED_BY[req]:
            return
        if self.strict:
            raise self.semantic(f"{what} needs requirement {req} (missing requirement {req})")
        text = f"{what} needs requirement {req}, which the domain does not declare"
        if text not in self.warnings:
            self.warnings.append(text)

    def syntax(self, node: SList, index: int, found: str, expected: Sequence[str]) -> Exception:
        """Build a syntax error at child ``index`` of ``node``."""
        return self.src.syntax_error(
            f"unexpected {found}", self.src.child_token(node, index), tuple(expected)
        )

    def expect_list(self, node: Node, parent: SList, index: int, what: str) -> SList:
        """Return ``node`` as a list, or raise a syntax error saying a list was expected."""
        if isinstance(node, list):
            return node
        raise self.syntax(parent, index, repr(node), (f"'(' ({what})",))

    def expect_name(self, parent: SList, index: int, what: str) -> str:
        """Return child ``index`` of ``parent`` as a name (not a variable, not a list)."""
        if index >= len(parent):
            raise self.syntax(parent, index, "')'", (what,))
        node = parent[index]
        if isinstance(node, str) and node[0] not in "?:":
            return node
        found = "'('" if isinstance(node, list) else repr(node)
        raise self.syntax(parent, index, found, (what,))

    def typed_list(
        self, node: SList, start: int, what: str, variables: bool
    ) -> list[tuple[str, tuple[str, ...], int]]:
        """Read ``a b - t c - (either t u) d`` from child ``start`` on.

        Returns ``(name, types, index)`` per name, types sorted, ``("object",)`` when untyped;
        ``index`` is the child's position (for messages).
        """
        out: list[tuple[str, tuple[str, ...], int]] = []
        pending: list[tuple[str, int]] = []
        i = start
        while i < len(node):
            item = node[i]
            if item == "-":
                if i + 1 >= len(node):
                    raise self.syntax(node, i + 1, "')'", ("a type",))
                tags = self._type_tags(node, i + 1)
                if not pending:
                    raise self.syntax(node, i, "'-'", (f"a {what}",))
                out.extend((n, tags, j) for n, j in pending)
                pending = []
                i += 2
                continue
            if isinstance(item, str) and len(item) > 1 and item[0] == "-" and pending:
                # `?c -compressor` (IPC fridge): VAL reads it as `?c - compressor`
                out.extend((n, (item[1:],), j) for n, j in pending)
                pending = []
                i += 1
                continue
            if not isinstance(item, str) or (item[0] == "?") is not variables or item[0] == ":":
                found = "'('" if isinstance(item, list) else repr(item)
                raise self.syntax(node, i, found, (f"a {what}", "'-'", "')'"))
            pending.append((item, i))
            i += 1
        out.extend((n, ("object",), j) for n, j in pending)
        return out

    def _type_tags(self, node: SList, i: int) -> tuple[str, ...]:
        item = node[i]
        if isinstance(item, str):
            return (item,)
        if item and item[0] == "either" and all(isinstance(t, str) for t in item[1:]):
            return tuple(sorted({str(t) for t in item[1:]}))
        raise self.syntax(node, i, "'('", ("a type", "(either ...)"))


@dataclass
class FormulaReader:
    """Lift condition formulas (preconditions, goals, ``when`` conditions) into ``Formula``.

    ``constants`` are the names allowed as terms besides variables: the domain's constants in
    a domain, every object in a problem.
    """

    check: Checker
    predicates: Mapping[str, tuple[tuple[str, ...], ...]]
    constants: Mapping[str, str]
    types: Mapping[str, object]

    def formula(self, node: Node, scope: frozenset[str], where: str) -> Formula:
        """Lift one condition; ``scope`` holds the variables in scope."""
        if not isinstance(node, list):
            raise self.check.semantic(f"{where}: expected a condition, got {node!r}")
        if not node:
            return Formula("and")
        head = node[0]
        if head == "and":
            return Formula("and", parts=tuple(self.formula(p, scope, where) for p in node[1:]))
        if head in ("or", "imply"):
            self.check.require(":disjunctive-preconditions", f"{where}: ({head} ...)")
            parts = tuple(self.formula(p, scope, where) for p in node[1:])
            if head == "imply":
                if len(parts) != 2:
                    raise self.check.semantic(f"{where}: imply takes 2 conditions")
                return Formula("or", parts=(Formula("not", parts=(parts[0],)), parts[1]))
            return Formula("or", parts=parts)
        if head == "not":
            if len(node) != 2:
                raise self.check.semantic(f"{where}: not takes one condition")
            inner = self.formula(node[1], scope, where)
            if inner.op == "atom":
                self.check.require(
                    ":negative-preconditions", f"{where}: negative condition (not {_text(node[1])})"
                )
            elif inner.op != "eq":
                self.check.require(
                    ":disjunctive-preconditions", f"{where}: (not (...)) of a formula"
                )
            return Formula("not", parts=(inner,))
        if head in ("forall", "exists"):
            req = ":universal-preconditions" if head == "forall" else ":existential-preconditions"
            self.check.require(req, f"{where}: ({head} ...)")
            if len(node) != 3 or not isinstance(node[1], list):
                raise self.check.semantic(f"{where}: ({head} (variables) condition) expected")
            params = self.parameters(node[1], where)
            inner_scope = scope | {p.name for p in params}
            body = self.formula(node[2], inner_scope, where)
            return Formula(head, parts=(body,), params=params)
        if head == "=":
            self.check.require(":equality", f"{where}: (= ...)")
            terms = self.terms(node, scope, where)
            if len(terms) != 2:
                raise self.check.semantic(f"{where}: (= ...) takes 2 terms, got {len(terms)}")
            return Formula("eq", terms=terms)
        if head in ("<", ">", "<=", ">="):
            raise self.check.unsupported(
                f"{where}: numeric conditions ({head} ...) are not supported"
            )
        if not isinstance(head, str):
            raise self.check.semantic(f"{where}: expected a predicate name, got a list")
        return Formula("atom", atom=self.template(node, scope, where))

    def parameters(
        self, node: SList, where: str, start: int = 0, distinct: bool = True
    ) -> tuple[Parameter, ...]:
        """Lift a typed variable list, checking its types and (if ``distinct``) that names
        differ; a predicate's declaration may repeat a name (IPC logistics00: ``(in ?obj
        ?obj)``), VAL accepts it."""
        params: list[Parameter] = []
        seen: set[str] = set()
        for name, tags, _ in self.check.typed_list(node, start, "variable (?x)", variables=True):
            self.check_types(tags, f"{where}: variable {name} has")
            if distinct and name in seen:
                raise self.check.semantic(f"{where}: duplicate parameter names ({name})")
            seen.add(name)
            params.append(Parameter(name, tags))
        return tuple(params)

    def check_types(self, tags: tuple[str, ...], where: str) -> None:
        """Check that every type tag is declared (``object`` always is)."""
        for tag in tags:
            if tag != "object":
                self.check.require(":typing", f"{where} type {tag!r}")
                if tag not in self.types:
                    raise self.check.semantic(f"{where} undeclared type {tag!r}")

    def terms(self, node: SList, scope: frozenset[str], where: str) -> tuple[str, ...]:
        """Return the terms of an atom-shaped list, checked against scope and constants."""
        out = []
        for t in node[1:]:
            if not isinstance(t, str):
                raise self.check.unsupported(f"{where}: nested term {_text(t)} is not supported")
            if t[0] == "?":
                if t not in scope:
                    raise self.check.semantic(f"{where}: undeclared variable {t}")
            elif t not in self.constants:
                raise self.check.semantic(f"{where}: undeclared constant {t!r}")
            out.append(t)
        return tuple(out)

    def template(self, node: SList, scope: frozenset[str], where: str) -> AtomTemplate:
        """Lift ``(pred term ...)``, checking the predicate, its arity and its terms."""
        pname = str(node[0])
        sig = self.predicates.get(pname)
        if sig is None:
            raise self.check.semantic(f"{where}: undeclared predicate {pname!r}")
        terms = self.terms(node, scope, where)
        if len(terms) != len(sig):
            raise self.check.semantic(
                f"{where}: predicate {pname!r} takes {len(sig)} argument(s), got {len(terms)}"
            )
        return AtomTemplate(pname, terms)


def _text(node: Node) -> str:
    if isinstance(node, str):
        return node
    return "(" + " ".join(_text(n) for n in node) + ")"


def node_text(node: Node) -> str:
    """Write an s-expression back as PDDL text (for messages)."""
    return _text(node)


def split_conjunction(
    f: Formula,
) -> tuple[
    list[AtomTemplate],
    list[AtomTemplate],
    list[tuple[str, str]],
    list[tuple[str, str]],
    list[Formula],
]:
    """Split a formula's top-level conjunction into literals, (in)equalities and the rest."""
    pos: list[AtomTemplate] = []
    neg: list[AtomTemplate] = []
    equal: list[tuple[str, str]] = []
    distinct: list[tuple[str, str]] = []
    rest: list[Formula] = []
    todo = [f]  # a stack, children pushed in reverse: file order, linear time
    while todo:
        g = todo.pop()
        if g.op == "and":
            todo.extend(reversed(g.parts))
        elif g.op == "atom" and g.atom is not None:
            pos.append(g.atom)
        elif g.op == "eq":
            equal.append((g.terms[0], g.terms[1]))
        elif g.op == "not" and g.parts[0].op == "atom" and g.parts[0].atom is not None:
            neg.append(g.parts[0].atom)
        elif g.op == "not" and g.parts[0].op == "eq":
            distinct.append((g.parts[0].terms[0], g.parts[0].terms[1]))
        else:
            rest.append(g)
    return pos, neg, equal, distinct, rest
