"""Write a generated problem as PDDL text, deterministically.

The generators need a writer that depends only on the facts handed to it (not on a parsed
``Task`` or on any set ordering), so that the same problem is always the same bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

#: A ground atom ``(predicate, (arg, ...))``: the same shape as ``nsplan.model.Atom``.
Atom: TypeAlias = tuple[str, tuple[str, ...]]


def atom_text(atom: Atom) -> str:
    """Write one atom as PDDL: ``(on b1 b2)``."""
    pred, args = atom
    return f"({pred} {' '.join(args)})" if args else f"({pred})"


def render_problem(
    name: str,
    domain_name: str,
    objects: Sequence[tuple[str, str]],
    init: Sequence[Atom],
    goal: Sequence[Atom],
    untyped: str = "object",
) -> str:
    """Render a STRIPS problem; objects are grouped by type in order of first appearance.

    Objects whose type is ``untyped`` are listed without ``- type`` so that problems of
    untyped domains (IPC-1998 gripper) stay valid without ``:typing``.
    """
    groups: dict[str, list[str]] = {}
    for obj, typ in objects:
        groups.setdefault(typ, []).append(obj)
    lines = [f"(define (problem {name})", f"  (:domain {domain_name})", "  (:objects"]
    for typ, names in groups.items():  # dicts keep insertion order: deterministic
        suffix = "" if typ == untyped else f" - {typ}"
        lines.append(f"    {' '.join(names)}{suffix}")
    lines[-1] += ")"
    lines.append("  (:init")
    lines.extend(f"    {atom_text(a)}" for a in init)
    lines[-1] += ")"
    lines.append("  (:goal (and")
    lines.extend(f"    {atom_text(a)}" for a in goal)
    lines[-1] += ")))"
    return "\n".join(lines) + "\n"
