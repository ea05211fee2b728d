"""What a decomposer is and returns: ordered subgoals, the last one the original goal.

Every decomposer (the language model's, the goal agenda, none) has the same
``decompose(task, state, goal, budget) -> Decomposition`` signature so the subgoal loop and
multi-level re-decomposition never branch on which one they were given. A decomposition
also keeps a JSON-able account of what was dropped, merged or skipped and why, because a
subgoal silently changed is a result nobody can check.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from nsplan.model import Literal

if TYPE_CHECKING:
    from nsplan.model import State, Task
    from nsplan.planners import Budget

__all__ = [
    "Decomposer",
    "Decomposition",
    "NoDecomposer",
    "cumulative",
    "finish_subgoals",
]

Subgoal = tuple[Literal, ...]


@dataclass(frozen=True, slots=True)
class Decomposition:
    """Ordered subgoals (each a conjunction of literals) and the record of how they came.

    ``subgoals[-1]`` is always the goal that was decomposed (see ``finish_subgoals``).
    ``record`` is JSON-able: the decomposer's name, its notes on dropped/merged/skipped
    subgoals, and whatever it wants a trace to show (prompts, answers, orderings).
    ``ok`` is False when the decomposer could not do its job (an unusable model answer) and
    fell back to the undivided goal; the record then says why. ``timed_out`` says that the
    reason was the time it was given running out (the pipeline then decides whether the
    undivided goal may be planned, see ``NeuroSymbolicPlanner``).
    """

    subgoals: tuple[Subgoal, ...]
    record: Mapping[str, Any] = field(default_factory=dict, hash=False, compare=False)
    ok: bool = True
    timed_out: bool = False

    def __post_init__(self) -> None:
        if not self.subgoals:
            raise ValueError("a decomposition needs at least one subgoal (the goal itself)")
        object.__setattr__(self, "record", MappingProxyType(dict(self.record)))

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form: subgoals as literal strings plus the record."""
        record: dict[str, Any] = {
            "ok": self.ok,
            "subgoals": [[str(lit) for lit in sg] for sg in self.subgoals],
            **dict(self.record),
        }
        if self.timed_out:  # only then, so that other records keep their shape
            record["timed_out"] = True
        return record


@runtime_checkable
class Decomposer(Protocol):
    """Anything that splits a goal, from a state, into ordered subgoals."""

    @property
    def name(self) -> str:
        """Return a short, stable name for records ("agenda", "llm", "none")."""
        ...

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Return ordered subgoals from ``state``; the last one is ``goal``."""
        ...


class NoDecomposer:
    """The ablation: one subgoal, the goal itself."""

    @property
    def name(self) -> str:
        """Return the record name."""
        return "none"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Return the goal as the only subgoal."""
        return Decomposition((tuple(goal),), {"decomposer": "none", "notes": []})


def cumulative(groups: Iterable[Sequence[Literal]], base: Sequence[Literal] = ()) -> list[Subgoal]:
    """Turn ordered groups of literals into cumulative subgoals (each keeps the ones before).

    Subgoal ``i`` is ``base`` plus groups ``0..i``: once reached, a literal stays required,
    so a later sub-plan cannot silently undo an earlier subgoal.
    """
    out: list[Subgoal] = []
    acc: list[Literal] = list(base)
    for group in groups:
        for lit in group:
            if lit not in acc:
                acc.append(lit)
        out.append(tuple(acc))
    return out


def finish_subgoals(
    subgoals: Sequence[Sequence[Literal]],
    goal: Sequence[Literal],
    state: State,
    notes: list[dict[str, Any]],
) -> tuple[Subgoal, ...]:
    """Clean a subgoal sequence: skip duplicates and ones that hold, end with ``goal``.

    A subgoal that already holds in ``state`` or repeats the one before it would cost a
    planner call for nothing; it is skipped and noted. A subgoal that asks for a literal and
    its negation is self-contradictory: it is merged into the next one (dropped, with a note).
    The original goal is appended unless the last subgoal already equals it (as a set).
    """
    out: list[Subgoal] = []
    goal_set = frozenset(goal)
    for index, sg in enumerate(subgoals):
        lits = tuple(dict.fromkeys(sg))
        atoms_pos = {lit.atom for lit in lits if lit.positive}
        if any(not lit.positive and lit.atom in atoms_pos for lit in lits):
            notes.append({"subgoal": index, "action": "merged", "reason": "contradicts itself"})
            continue
        if not lits:
            notes.append({"subgoal": index, "action": "skipped", "reason": "empty"})
            continue
        if all(lit.holds(state) for lit in lits) and frozenset(lits) != goal_set:
            notes.append({"subgoal": index, "action": "skipped", "reason": "already holds"})
            continue
        if out and frozenset(out[-1]) == frozenset(lits):
            notes.append({"subgoal": index, "action": "skipped", "reason": "repeats the previous"})
            continue
        out.append(lits)
    if not out or frozenset(out[-1]) != goal_set:
        out.append(tuple(goal))
    return tuple(out)
