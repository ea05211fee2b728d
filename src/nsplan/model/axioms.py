"""Derived predicates (PDDL axioms): stratification, grounding and evaluation to a fixpoint.

A derived atom is never set by an action: it is true in a state exactly when the state's
basic atoms make it true through the ``(:derived (p ?x) body)`` rules, as VAL and Fast
Downward evaluate them. Rules are stratified: a derived predicate may depend negatively
only on derived predicates of a lower stratum, so each stratum is the least fixpoint of
its rules over the strata below it (a domain without such an order is refused when it is
read, naming the predicates of the offending cycle).

Evaluation goes through the strongly connected components of the dependency graph in
topological order (a finer order than the strata, and as correct: negative dependencies
always point to earlier components). Inside one component the rules are monotone in its
own atoms, so a rule that is false now can only become true once an atom of its own
component that it needs does: a worklist re-checks just those rules, instead of sweeping
every rule until nothing changes.

Speed: a ground body walked as a ``Condition`` tree cost about 60 us per check (recursive
calls and generators); expanded into conjunctions of literals (at most ``_DNF_LIMIT`` per
body) a check is two set operations in C. A derived 10-block blocksworld (111 ground
rules, 900 conjunctions) derives a state in about 0.1 ms; 50 blocks (125,000 conjunctions
for ``above``) about 20 ms, most of it the ``above`` closure itself.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass

from nsplan.model.atoms import Atom, State
from nsplan.model.formula import (
    FALSE,
    TRUE,
    Condition,
    Formula,
    Parameter,
    conjoin,
    disjoin,
    negate,
    quantified_bindings,
)
from nsplan.model.graph import strongly_connected_components

__all__ = ["AxiomEvaluator", "DerivedRule", "derived_dependencies", "stratify"]


@dataclass(frozen=True, slots=True)
class DerivedRule:
    """One ``(:derived (predicate ?x ...) body)`` rule; ``params`` are the head's variables."""

    predicate: str
    params: tuple[Parameter, ...]
    body: Formula


def _polar_atoms(f: Formula, positive: bool, out: list[tuple[str, bool]]) -> None:
    if f.op == "atom" and f.atom is not None:
        out.append((f.atom.predicate, positive))
    elif f.op == "not":
        _polar_atoms(f.parts[0], not positive, out)
    else:
        for part in f.parts:
            _polar_atoms(part, positive, out)


def derived_dependencies(
    rules: Sequence[DerivedRule],
) -> dict[str, list[tuple[str, bool]]]:
    """Map each derived predicate to the derived predicates its rules use, with polarity.

    ``True`` is a positive use. Under ``not`` the polarity flips (``imply`` was read as
    ``(or (not a) b)``); a predicate used both ways is listed both ways. Order: rule order.
    """
    heads = {r.predicate for r in rules}
    deps: dict[str, list[tuple[str, bool]]] = {r.predicate: [] for r in rules}
    for rule in rules:
        found: list[tuple[str, bool]] = []
        _polar_atoms(rule.body, True, found)
        for dep in found:
            if dep[0] in heads and dep not in deps[rule.predicate]:
                deps[rule.predicate].append(dep)
    return deps


def stratify(rules: Sequence[DerivedRule]) -> tuple[tuple[str, ...], ...] | str:
    """Return the derived predicates grouped by component, in evaluation order, or a reason.

    The reason (a string) names a cycle that goes through a negative dependency, which no
    stratification can order; the caller turns it into a typed error. Components come out
    in topological order with ties broken by name, so evaluation order never depends on
    the hash seed.
    """
    deps = derived_dependencies(rules)
    components = [
        tuple(sorted(comp))
        for comp in strongly_connected_components(
            sorted(deps), lambda v: sorted({w for w, _ in deps[v]})
        )
    ]
    for comp in components:
        members = set(comp)
        for p in comp:
            for q, positive in deps[p]:
                if not positive and q in members:
                    cycle = " and ".join(repr(c) for c in comp)
                    return (
                        f"derived predicates {cycle} are not stratifiable: {p!r} depends "
                        f"negatively on {q!r}, which depends on {p!r} again (negation is "
                        "allowed only on predicates of a lower stratum)"
                    )
    return tuple(components)


def _simplify(cond: Condition, fixed: frozenset[str], facts: AbstractSet[Atom]) -> Condition:
    """Decide the atoms of ``fixed`` predicates (static: true iff in ``facts``)."""
    if cond.op == "atom":
        if cond.atom is not None and cond.atom[0] in fixed:
            return TRUE if cond.atom in facts else FALSE
        return cond
    parts = [_simplify(p, fixed, facts) for p in cond.parts]
    if cond.op == "not":
        inner = parts[0]
        return negate(inner)
    return conjoin(parts) if cond.op == "and" else disjoin(parts)


def _positive_atoms(cond: Condition) -> frozenset[Atom]:
    """Return the atoms a condition needs true whatever else holds (its top-level ones)."""
    if cond.op == "atom" and cond.atom is not None:
        return frozenset((cond.atom,))
    if cond.op == "and":
        return frozenset(a for p in cond.parts if p.op == "atom" for a in p.atoms())
    return frozenset()


#: A ground rule body in disjunctive normal form: a head and one conjunction of literals,
#: or (``general`` set) a body too large to expand, evaluated as a ``Condition``.
_Clause = tuple[Atom, frozenset[Atom], frozenset[Atom], Condition | None]

#: The most conjunctions one ground body may expand into; beyond, it stays a formula.
_DNF_LIMIT = 64

_Conj = tuple[frozenset[Atom], frozenset[Atom]]


def _dnf(cond: Condition, positive: bool) -> list[_Conj] | None:
    """Expand ``cond`` (negated if not ``positive``) into conjunctions of literals.

    Returns None when the expansion would exceed ``_DNF_LIMIT`` conjunctions. Contradictory
    conjunctions (an atom both required and forbidden) are dropped.
    """
    if cond.op == "atom" and cond.atom is not None:
        one = frozenset((cond.atom,))
        return [(one, frozenset())] if positive else [(frozenset(), one)]
    if cond.op == "not":
        return _dnf(cond.parts[0], not positive)
    conjunctive = (cond.op == "and") is positive
    if not conjunctive:  # a disjunction: the children's conjunctions side by side
        out: list[_Conj] = []
        for part in cond.parts:
            sub = _dnf(part, positive)
            if sub is None or len(out) + len(sub) > _DNF_LIMIT:
                return None
            out.extend(sub)
        return out
    acc: list[_Conj] = [(frozenset(), frozenset())]
    for part in cond.parts:
        sub = _dnf(part, positive)
        if sub is None or len(acc) * len(sub) > _DNF_LIMIT:
            return None
        acc = [
            (p1 | p2, n1 | n2) for p1, n1 in acc for p2, n2 in sub if (p1 | p2).isdisjoint(n1 | n2)
        ]
    return acc


class AxiomEvaluator:
    """The ground rules of one task, and the closure of a state under them.

    Built once per task (``Task.derive``): ground bodies have their static atoms decided
    against the task's initial state and are expanded into conjunctions of literals
    (clauses), so one check is two C-level set tests instead of a walk over a formula. A
    clause is looked at only when it can fire: at the start of its component if its
    trigger (an atom of a lower stratum or a basic atom, fixed by then) is true, and later
    when an atom of its own component that it needs becomes true.
    """

    __slots__ = ("predicates", "rules", "_clauses", "_groups")

    def __init__(
        self,
        rules: Sequence[DerivedRule],
        components: tuple[tuple[str, ...], ...],
        objects_of_type: Mapping[str, tuple[str, ...]],
        static: frozenset[str],
        static_facts: AbstractSet[Atom],
    ) -> None:
        self.predicates = frozenset(r.predicate for r in rules)
        ground: dict[str, list[tuple[Atom, Condition]]] = {p: [] for p in self.predicates}
        for rule in rules:
            for binding in quantified_bindings(rule.params, {}, objects_of_type):
                body = _simplify(rule.body.ground(binding, objects_of_type), static, static_facts)
                if body == FALSE:
                    continue
                head = (rule.predicate, tuple(binding[p.name] for p in rule.params))
                ground[rule.predicate].append((head, body))
        #: Every ground rule as (head, body), in component order.
        self.rules: tuple[tuple[Atom, Condition], ...] = tuple(
            r for comp in components for p in comp for r in ground[p]
        )
        clauses: list[_Clause] = []
        # Per component: (clauses always checked first, trigger -> clauses, watched -> clauses)
        groups: list[
            tuple[tuple[int, ...], dict[Atom, tuple[int, ...]], dict[Atom, tuple[int, ...]]]
        ] = []
        for comp in components:
            members = frozenset(comp)
            first: list[int] = []
            triggers: dict[Atom, list[int]] = {}
            watching: dict[Atom, list[int]] = {}
            for p in comp:
                for head, body in ground[p]:
                    expanded = _dnf(body, True)
                    parts: list[_Clause] = (
                        [(head, frozenset(), frozenset(), body)]
                        if expanded is None
                        else [(head, pos, neg, None) for pos, neg in expanded]
                    )
                    for clause in parts:
                        i = len(clauses)
                        clauses.append(clause)
                        general = clause[3]
                        mentioned = general.atoms() if general is not None else clause[1]
                        inside = sorted(a for a in mentioned if a[0] in members)
                        for atom in inside:
                            watching.setdefault(atom, []).append(i)
                        outside = sorted(a for a in clause[1] if a[0] not in members)
                        if outside:
                            triggers.setdefault(outside[0], []).append(i)
                        elif general is not None or not inside:
                            first.append(i)
            groups.append(
                (
                    tuple(first),
                    {a: tuple(v) for a, v in triggers.items()},
                    {a: tuple(v) for a, v in watching.items()},
                )
            )
        self._clauses = tuple(clauses)
        self._groups = tuple(groups)

    def basic(self, state: Iterable[Atom]) -> State:
        """Return ``state`` without its derived atoms."""
        derived = self.predicates
        return frozenset(a for a in state if a[0] not in derived)

    def derive(self, state: Iterable[Atom]) -> State:
        """Return the basic atoms of ``state`` together with every derived atom they imply.

        Derived atoms already in ``state`` are dropped first and recomputed, so the result
        depends only on the basic atoms (and ``derive`` of a derived state is the same).
        """
        current = set(self.basic(state))
        clauses = self._clauses
        for first, triggers, watching in self._groups:
            todo = list(first)
            if len(triggers) <= len(current):
                for atom, ids in triggers.items():
                    if atom in current:
                        todo.extend(ids)
            else:
                for atom in current:
                    todo.extend(triggers.get(atom, ()))
            while todo:
                head, pos, neg, general = clauses[todo.pop()]
                if head in current:
                    continue
                if general is None:
                    if not (pos <= current and neg.isdisjoint(current)):
                        continue
                elif not general.holds(current):
                    continue
                current.add(head)
                todo.extend(watching.get(head, ()))
        return frozenset(current)

    def relaxed_rules(self) -> list[tuple[frozenset[Atom], Atom]]:
        """Return each ground clause as (atoms it needs, head), ignoring negation.

        An over-approximation for reachability in the delete relaxation (a clause kept as a
        formula needs only the positive atoms of its top-level conjunction).
        """
        return [
            (_positive_atoms(general) if general is not None else pos, head)
            for head, pos, _, general in self._clauses
        ]
