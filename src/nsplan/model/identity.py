"""Name a problem by what it contains: a canonical hash of its init and goal.

Two generated problems with different seeds can be the same problem (Blocksworld-new at
n = 2 has only two), so "held out" and "distinct" are decided by content, never by seed or
index. Object names count as written (no renaming up to isomorphism: a model sees names), the
order of facts and goal literals does not, and the domain's name is part of the key.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

from nsplan.model.atoms import Atom, Literal, atom_str
from nsplan.model.task import Task

__all__ = ["content_hash", "problem_hash"]

#: Hex digits kept: 64 bits, collisions negligible for millions of problems.
_DIGITS = 16


def content_hash(
    domain_name: str,
    init: Iterable[Atom],
    goal: Iterable[Literal],
    extra: str = "",
) -> str:
    """Hash a (state, goal) pair of a domain; a sub-problem is hashed the same way."""
    lines = [f"domain {domain_name.lower()}"]
    lines += sorted(atom_str(a) for a in init)
    lines.append("goal")
    lines += sorted(str(lit) for lit in goal)
    if extra:
        lines += ["extra", extra]
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()[:_DIGITS]


def problem_hash(task: Task) -> str:
    """Hash a task's init and goal (and numeric values or a non-literal goal, if any)."""
    extra = []
    if task.goal_condition is not None:
        extra.append(f"goal-condition {task.goal_condition}")
    if task.numeric:
        extra += sorted(f"(= {atom_str(a)} {v})" for a, v in task.numeric.items())
    return content_hash(task.domain_name, task.init, task.goal, "\n".join(extra))
