"""Formulation accuracy: does a formulated problem say what the true one says, up to renaming?

A model may call ``b1`` what the generator called ``b2``; that is the same problem if some
bijection between objects of equal type maps the formulated initial facts and goal onto the
true ones. Trying all bijections is factorial, so the search first refines objects by what
the facts say about them (colour refinement: type, then the multiset of (predicate, argument
position, colours of the other arguments), repeated until stable, computed on both problems
with one shared colour table) and then backtracks only among objects of the same colour,
checking each partial mapping against the true facts. Domain constants map to themselves.

When no exact bijection exists the precision and recall come from the best of two mappings:
the identity on names (models usually keep the scene's names) and a greedy mapping that
assigns each object, rarest colour first, the candidate that matches most facts so far. That
is a lower bound on the best achievable overlap, stated as such in ``FormulationScore``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from nsplan.model.task import Task

__all__ = ["FormulationScore", "formulation_accuracy"]

#: A fact of either part: ("init"|"goal+"|"goal-", predicate, args).
_Fact = tuple[str, str, tuple[str, ...]]

#: Backtracking nodes before the exact search gives up (then ``exact`` is decided greedily).
_NODE_LIMIT = 200_000


@dataclass(frozen=True, slots=True)
class FormulationScore:
    """How close a formulated problem is to the true one.

    ``exact`` means an object bijection maps the initial facts and the goal exactly.
    Precision and recall are over facts under ``mapping`` (formulated name -> true name); when
    ``exact`` is False they are a lower bound on the best mapping's (see the module docstring).
    An empty formulated set has precision 1 only if the true set is empty too.
    """

    exact: bool
    init_precision: float
    init_recall: float
    goal_precision: float
    goal_recall: float
    mapping: tuple[tuple[str, str], ...]
    same_objects: bool
    formulated: bool

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "formulated": self.formulated,
            "exact": self.exact,
            "same_objects": self.same_objects,
            "init_precision": self.init_precision,
            "init_recall": self.init_recall,
            "goal_precision": self.goal_precision,
            "goal_recall": self.goal_recall,
            "mapping": [list(p) for p in self.mapping],
        }


def _facts(task: Task) -> frozenset[_Fact]:
    init = {("init", p, args) for p, args in task.init}
    goal = {("goal+" if lit.positive else "goal-", lit.atom[0], lit.atom[1]) for lit in task.goal}
    return frozenset(init | goal)


def _objects(task: Task) -> dict[str, str]:
    return {o: t for o, t in task.objects.items() if o not in task.constants}


def _refine(
    facts_a: frozenset[_Fact],
    objs_a: Mapping[str, str],
    facts_b: frozenset[_Fact],
    objs_b: Mapping[str, str],
) -> tuple[dict[str, int], dict[str, int]]:
    """Colour both problems' objects with one shared table until the partition is stable."""

    def initial(objs: Mapping[str, str]) -> dict[str, object]:
        return {o: ("type", t) for o, t in objs.items()}

    col_a, col_b = initial(objs_a), initial(objs_b)
    table = _table(col_a, col_b)
    ca = {o: table[c] for o, c in col_a.items()}
    cb = {o: table[c] for o, c in col_b.items()}
    classes = len(set(ca.values()) | set(cb.values()))
    for _ in range(len(objs_a) + len(objs_b) + 1):
        sig_a, sig_b = _signatures(facts_a, ca), _signatures(facts_b, cb)
        table = _table(sig_a, sig_b)
        ca = {o: table[s] for o, s in sig_a.items()}
        cb = {o: table[s] for o, s in sig_b.items()}
        now = len(set(ca.values()) | set(cb.values()))
        if now == classes:
            break
        classes = now
    return ca, cb


def _table(a: Mapping[str, object], b: Mapping[str, object]) -> dict[object, int]:
    # repr-sorted so colour numbers do not depend on hash order.
    keys = sorted({*a.values(), *b.values()}, key=repr)
    return {k: i for i, k in enumerate(keys)}


def _signatures(facts: frozenset[_Fact], colour: Mapping[str, int]) -> dict[str, object]:
    occ: dict[str, list[tuple[object, ...]]] = {o: [] for o in colour}
    for kind, pred, args in facts:
        cols = tuple(colour.get(a, -1) if a in colour else a for a in args)
        for i, a in enumerate(args):
            if a in occ:
                occ[a].append((kind, pred, i, cols))
    return {o: (colour[o], tuple(sorted(occ[o], key=repr))) for o in colour}


def _map(fact: _Fact, mapping: Mapping[str, str]) -> _Fact | None:
    args = []
    for a in fact[2]:
        m = mapping.get(a)
        if m is None:
            return None
        args.append(m)
    return (fact[0], fact[1], tuple(args))


def formulation_accuracy(result_task: Task | None, truth_task: Task) -> FormulationScore:
    """Score a formulated task against the true one (see the module docstring)."""
    truth = _facts(truth_task)
    if result_task is None:
        return FormulationScore(False, 0.0, 0.0, 0.0, 0.0, (), False, False)
    got = _facts(result_task)
    objs_r, objs_t = _objects(result_task), _objects(truth_task)
    fixed = {c: c for c in result_task.constants | truth_task.constants}
    same_objects = sorted(objs_r.values()) == sorted(objs_t.values())
    mapping: dict[str, str] | None = None
    if same_objects and len(got) == len(truth):
        mapping = _exact(got, objs_r, truth, objs_t, fixed)
    exact = mapping is not None
    if mapping is None:
        mapping = _best_partial(got, objs_r, truth, objs_t, fixed)
    full = mapping | fixed
    mapped = {f for f in (_map(x, full) for x in got) if f is not None}
    parts = {}
    for part, kinds in (("init", ("init",)), ("goal", ("goal+", "goal-"))):
        g = [x for x in got if x[0] in kinds]
        t = {x for x in truth if x[0] in kinds}
        hit = len({x for x in mapped if x[0] in kinds} & t)
        parts[part] = (_ratio(hit, len(g), len(t)), _ratio(hit, len(t), len(g)))
    return FormulationScore(
        exact=exact,
        init_precision=parts["init"][0],
        init_recall=parts["init"][1],
        goal_precision=parts["goal"][0],
        goal_recall=parts["goal"][1],
        mapping=tuple(sorted(mapping.items())),
        same_objects=same_objects,
        formulated=True,
    )


def _ratio(hit: int, total: int, other: int) -> float:
    if total == 0:
        return 1.0 if other == 0 else 0.0
    return hit / total


def _by_object(facts: frozenset[_Fact], objs: Mapping[str, str]) -> dict[str, list[_Fact]]:
    out: dict[str, list[_Fact]] = {o: [] for o in objs}
    for f in sorted(facts):
        for a in dict.fromkeys(f[2]):
            if a in out:
                out[a].append(f)
    return out


def _exact(
    got: frozenset[_Fact],
    objs_r: Mapping[str, str],
    truth: frozenset[_Fact],
    objs_t: Mapping[str, str],
    fixed: dict[str, str],
) -> dict[str, str] | None:
    """Find a bijection mapping ``got`` onto ``truth`` exactly, or None."""
    ca, cb = _refine(got, objs_r, truth, objs_t)
    by_colour: dict[int, list[str]] = {}
    for o in sorted(objs_t):
        by_colour.setdefault(cb[o], []).append(o)
    if sorted(ca.values()) != sorted(cb.values()):
        return None  # the colour histograms differ: no bijection can exist
    facts_of = _by_object(got, objs_r)
    # Facts over constants only must match as they are.
    if any(_map(f, fixed) not in truth for f in got if all(a in fixed for a in f[2])):
        return None
    order = sorted(objs_r, key=lambda o: (len(by_colour[ca[o]]), o))
    mapping: dict[str, str] = {}
    used: set[str] = set()
    nodes = 0

    def consistent(obj: str) -> bool:
        full = mapping | fixed
        for f in facts_of[obj]:
            m = _map(f, full)
            if m is not None and m not in truth:
                return False
        return True

    def search(i: int) -> bool:
        nonlocal nodes
        if i == len(order):
            return True
        obj = order[i]
        cands = by_colour[ca[obj]]
        # Try the same name first: the model usually keeps the scene's names.
        for cand in sorted(cands, key=lambda c: (c != obj, c)):
            if cand in used:
                continue
            nodes += 1
            if nodes > _NODE_LIMIT:
                return False
            mapping[obj] = cand
            used.add(cand)
            if consistent(obj) and search(i + 1):
                return True
            del mapping[obj]
            used.discard(cand)
        return False

    return dict(mapping) if search(0) else None


def _best_partial(
    got: frozenset[_Fact],
    objs_r: Mapping[str, str],
    truth: frozenset[_Fact],
    objs_t: Mapping[str, str],
    fixed: dict[str, str],
) -> dict[str, str]:
    """Return the better of the identity mapping and a greedy one (by matched facts)."""
    identity = {o: o for o, t in objs_r.items() if objs_t.get(o) == t}
    ca, cb = _refine(got, objs_r, truth, objs_t)
    facts_of = _by_object(got, objs_r)
    greedy: dict[str, str] = {}
    used: set[str] = set()
    for obj in sorted(objs_r, key=lambda o: (sum(1 for c in cb.values() if c == ca[o]), o)):
        best: tuple[int, int, str] | None = None
        for cand in sorted(t for t, typ in objs_t.items() if typ == objs_r[obj] and t not in used):
            trial = greedy | {obj: cand} | fixed
            score = sum(1 for f in facts_of[obj] if _map(f, trial) in truth)
            key = (score, int(cand == obj) + int(cb[cand] == ca[obj]), cand)
            if best is None or key[:2] > best[:2]:
                best = key
        if best is not None:
            greedy[obj] = best[2]
            used.add(best[2])

    def matched(m: Mapping[str, str]) -> int:
        full = dict(m) | dict(fixed)
        return sum(1 for f in got if _map(f, full) in truth)

    return greedy if matched(greedy) > matched(identity) else identity
