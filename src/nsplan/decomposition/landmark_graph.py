"""Fact landmarks on the delete relaxation, backchained from a goal fact (no model needed).

A fact ``q`` is a landmark of ``p`` from a state when every plan reaching ``p`` makes ``q``
true first. Hoffmann, Porteous and Sebastia (JAIR 2004) find candidates by backchaining:
the *first achievers* of ``p`` (the actions adding ``p`` that are reachable in the delete
relaxation before ``p`` is, i.e. with every action adding ``p`` removed) are the only
actions that can add ``p`` the first time, so the preconditions they all share are
landmarks of ``p``, ordered before it (greedy-necessary). Each candidate is then checked
the way they check theirs: with every action adding ``q`` removed, ``p`` must be
unreachable in the relaxation (one ``BitsetTask.relaxed_closure``, which also gives ``q``'s
own first achievers, so each fact costs one closure).

When the first achievers share no precondition, a predicate of which every first achiever
needs a fact that does not hold yet is a *disjunctive* landmark (theirs too: "one of the
grippers carries the ball"). A subgoal is a conjunction, so one disjunct is chosen: the
cheapest first achiever by h_add from the state, ties to the one whose facts name fewest
goal objects (so that a goal's own container is not used as a tool), then grounding order.
Chosen facts are a heuristic step, not landmarks, and are kept apart in the counts.

Each fact ``p`` gets one *step*: the landmarks (or chosen disjuncts) that must hold just
before ``p`` is achieved. They are preconditions of one action, so they can hold together.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from nsplan.planners.bitset import BitsetTask, bits

__all__ = ["LandmarkFinder", "Step"]

_INF = float("inf")
#: Steps of at most this many facts have their facts' pairwise orders compared.
_MAX_PAIRED = 4


@dataclass(frozen=True, slots=True)
class Step:
    """What must hold just before fact ``target`` is first achieved.

    ``facts``: verified landmarks of ``target`` (mask); ``chosen``: facts of the cheapest
    first achiever picked from a disjunctive landmark (mask); ``unreachable``: ``target``
    has no first achiever (the goal cannot be reached from the state at all).
    """

    target: int
    facts: int
    chosen: int
    unreachable: bool = False

    @property
    def mask(self) -> int:
        """Return every fact of the step."""
        return self.facts | self.chosen


class LandmarkFinder:
    """Find the step of each fact from one state (closures and steps are cached)."""

    def __init__(self, bt: BitsetTask, state: int, goal_objects: Iterable[str]) -> None:
        self.bt = bt
        self.state = state
        self._goal_objects = frozenset(goal_objects)
        self._adders: dict[int, list[int]] = {}
        for i, add in enumerate(bt.add):
            for bit in bits(add):
                self._adders.setdefault(bit, []).append(i)
        self._closures: dict[int, int] = {}
        self._steps: dict[int, Step] = {}
        self._undoes: dict[tuple[int, int], bool] = {}
        self._kept_costs: dict[int, dict[int, float]] = {}
        self._keepers: dict[int, list[int]] = {}
        self._cost = _h_add(bt, state)
        #: Candidates checked, and those the check refuted (should stay 0: first achievers
        #: are exact on the relaxation, the check guards the reasoning).
        self.checked = 0
        self.refuted = 0

    def closure_without(self, fact: int) -> int:
        """Return the relaxed closure of the state with every action adding ``fact`` removed."""
        found = self._closures.get(fact)
        if found is None:
            bit = 1 << fact
            add = self.bt.add
            allowed = [i for i in range(len(add)) if not add[i] & bit]
            found = self.bt.relaxed_closure(self.state, allowed)
            self._closures[fact] = found
        return found

    def cost(self, fact: int) -> float:
        """Return the fact's h_add cost from the state (inf when unreachable)."""
        return self._cost.get(fact, _INF)

    def first_achievers(self, fact: int) -> list[int]:
        """Return the actions that can add ``fact`` before it holds (relaxed-reachable)."""
        reach = self.closure_without(fact)
        pre = self.bt.pre
        return [i for i in self._adders.get(fact, ()) if pre[i] & reach == pre[i]]

    def side_effects(self, fact: int) -> int:
        """Return the other facts that hold after any first achiever of ``fact``.

        Those an achiever adds or needs and keeps: pouring an ingredient into the shaker
        leaves it unshaken whether it was clean (the pour adds it) or not (the pour needs it).
        """
        out = -1
        bt = self.bt
        first = self.first_achievers(fact)
        for i in first:
            out &= (bt.pre[i] | bt.add[i]) & bt.keep[i]
        return out & ~(1 << fact) if first else 0

    def cost_keeping(self, fact: int, kept: int) -> float:
        """Return ``fact``'s h_add cost once ``kept`` holds, using no action that deletes it.

        The price of reaching ``fact`` second: with a robot kept in the drop room, a pick
        elsewhere must be done by another robot. One h_add per ``kept``, cached.
        """
        costs = self._kept_costs.get(kept)
        if costs is None:
            costs = _h_add(self.bt, self._after(kept), self._keeping(kept))
            self._kept_costs[kept] = costs
        return costs.get(fact, _INF)

    def _keeping(self, fact: int) -> list[int]:
        """Return the actions that do not delete ``fact`` (cached)."""
        found = self._keepers.get(fact)
        if found is None:
            bit = 1 << fact
            keep = self.bt.keep
            found = self._keepers[fact] = [i for i in range(len(keep)) if keep[i] & bit]
        return found

    def _after(self, fact: int) -> int:
        """Return the state once ``fact`` is added by its cheapest first achievers.

        What they all delete is gone (the robot has left the room it was in); the rest of
        the state stays, as in the relaxation.
        """
        pre, keep, cost = self.bt.pre, self.bt.keep, self._cost
        first = self.first_achievers(fact)
        if not first:
            return self.state | 1 << fact
        price = {i: sum(cost.get(b, _INF) for b in bits(pre[i])) for i in first}
        best = min(price.values())
        kept = 0
        for i in first:
            if price[i] == best:
                kept |= keep[i]
        return (self.state & kept) | 1 << fact

    def undoes(self, fact: int, kept: int) -> bool:
        """Tell whether reaching ``fact`` seems to need ``kept`` undone first.

        True when ``fact`` is relaxed-unreachable from the state with ``kept`` true and
        ``fact`` false, using no action that deletes ``kept`` (a block cannot be clear while
        another stands on it). Cached per pair: one closure each.
        """
        key = (fact, kept)
        found = self._undoes.get(key)
        if found is None:
            start = (self.state | 1 << kept) & ~(1 << fact)
            found = not self.bt.relaxed_closure(start, self._keeping(kept)) >> fact & 1
            self._undoes[key] = found
        return found

    def is_landmark(self, fact: int, of: int) -> bool:
        """Tell whether ``of`` is relaxed-unreachable without the actions adding ``fact``."""
        return not self.closure_without(fact) >> of & 1

    def step(self, target: int) -> Step:
        """Return what must hold just before ``target`` (a fact not in the state) is added."""
        found = self._steps.get(target)
        if found is not None:
            return found
        pre = self.bt.pre
        first = self.first_achievers(target)
        if not first:
            found = Step(target, 0, 0, unreachable=True)
        else:
            shared = ~self.state
            for i in first:
                shared &= pre[i]
            facts = 0
            for bit in bits(shared):
                self.checked += 1
                if self.is_landmark(bit, target):
                    facts |= 1 << bit
                else:
                    self.refuted += 1
            chosen = 0 if facts else self._choose(first)
            found = Step(target, facts, chosen)
        self._steps[target] = found
        return found

    def _choose(self, first: list[int]) -> int:
        """Return the facts of the cheapest first achiever in the disjunctive predicates."""
        atoms, pre, state = self.bt.atoms, self.bt.pre, self.state
        preds: set[str] | None = None
        for i in first:
            names = {atoms[b][0] for b in bits(pre[i] & ~state)}
            preds = names if preds is None else preds & names
        if not preds:
            return 0
        # A predicate one first achiever needs only in facts that hold is satisfied already.
        for i in first:
            held = {atoms[b][0] for b in bits(pre[i] & state)}
            open_ = {atoms[b][0] for b in bits(pre[i] & ~state)}
            preds -= held - open_
        if not preds:
            return 0
        cost = self._cost

        def key(i: int) -> tuple[float, int, int]:
            open_bits = bits(pre[i] & ~state)
            named = sum(
                1
                for b in open_bits
                if atoms[b][0] in preds
                for arg in atoms[b][1]
                if arg in self._goal_objects
            )
            return (sum(cost.get(b, _INF) for b in open_bits), named, i)

        best = min(first, key=key)
        return sum(1 << b for b in bits(pre[best] & ~state) if atoms[b][0] in preds)


def _h_add(bt: BitsetTask, state: int, allowed: list[int] | None = None) -> dict[int, float]:
    """Return each reachable fact's h_add cost from ``state`` (unit action costs).

    ``allowed``: the indices of the actions that may be used (default: all).
    """
    cost: dict[int, float] = dict.fromkeys(bits(state), 0.0)
    pre_bits = bt.pre_bits
    actions = range(len(pre_bits)) if allowed is None else allowed
    add_bits = {i: bits(bt.add[i]) for i in actions}
    changed = True
    while changed:
        changed = False
        for i in actions:
            needed = pre_bits[i]
            total = 1.0
            for b in needed:
                c = cost.get(b)
                if c is None:
                    break
                total += c
            else:
                for b in add_bits[i]:
                    if total < cost.get(b, _INF):
                        cost[b] = total
                        changed = True
    return cost


def walk_steps(
    finder: LandmarkFinder,
    target: int,
    depth: int,
    kept: int,
    over: Callable[[], bool],
    steps: list[Step],
    out: list[int],
) -> None:
    """Append the subgoals (fact masks) that lead to ``target`` to ``out``, earliest first.

    The facts of ``target``'s step are reached one at a time, each kept once reached (they
    must hold together for the achiever), and each after its own step, up to ``depth``
    levels: landmarks' landmarks first, as the greedy-necessary orderings ask. The facts
    go in ``_sibling_order``; a fact that a first achiever of an earlier one adds comes
    free and gets no steps of its own (pouring into the shaker makes it unshaken). Every step
    computed on the way is appended to ``steps``.
    """
    if depth <= 0 or finder.state >> target & 1 or over():
        return
    step = finder.step(target)
    steps.append(step)
    if step.unreachable:
        return
    acc = 0
    free = 0
    for fact in _sibling_order(finder, step.mask):
        if not free >> fact & 1:
            walk_steps(finder, fact, depth - 1, kept | acc, over, steps, out)
        acc |= 1 << fact
        free |= finder.side_effects(fact)
        out.append(kept | acc)


def _sibling_order(finder: LandmarkFinder, mask: int) -> list[int]:
    """Order the facts of one step: side effects of another last, then cheaper together first.

    A fact that holds after any first achiever of another comes free after it (shaking
    makes the shaker both shaken and holding the cocktail). Of two facts ``f`` and ``g``,
    ``f`` goes first when reaching ``f`` and then ``g`` without undoing ``f`` is cheaper
    (h_add, ``cost_keeping``) than the other way round: a gripper picks the ball up before
    its robot moves to the drop room, since from there the pick would need the robot to
    leave again. The fact ordered before more others goes first; ties go to the costlier
    fact, then to the one with fewer first achievers (the more specific), then the lower bit.
    """
    facts = bits(mask)
    effects = {f: finder.side_effects(f) for f in facts}
    side = {f: any(effects[g] >> f & 1 for g in facts if g != f) for f in facts}
    wins = dict.fromkeys(facts, 0)
    if len(facts) <= _MAX_PAIRED:
        for f in facts:
            for g in facts:
                if f < g and not side[f] and not side[g]:
                    f_first = finder.cost(f) + finder.cost_keeping(g, f)
                    g_first = finder.cost(g) + finder.cost_keeping(f, g)
                    if f_first < g_first:
                        wins[f] += 1
                    elif g_first < f_first:
                        wins[g] += 1

    def key(f: int) -> tuple[bool, int, float, int, int]:
        return (side[f], -wins[f], -finder.cost(f), len(finder.first_achievers(f)), f)

    return sorted(facts, key=key)
