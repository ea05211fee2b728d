"""Write problems as PDDL text, deterministically, from model values only.

This lives in the model layer, not in ``nsplan.pddl``, so that ``Task.problem_pddl`` needs
no import of the reader: the layers stay one-way (``pddl`` -> ``model``).
``nsplan.pddl.writer`` re-exports these functions, and the benchmark generators write
through them, so there is one problem writer and one ``Atom`` type.

Output depends only on the values handed in, never on set order: the same task always gives
the same bytes (cache keys and generated benchmark files rely on it).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

from nsplan.model.atoms import Atom, atom_str

if TYPE_CHECKING:
    from nsplan.model.task import Task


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
    untyped domains (IPC-1998 gripper) stay valid without ``:typing``. Facts keep the order
    given (generators choose it).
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
    lines.extend(f"    {atom_str(a)}" for a in init)
    lines[-1] += ")"
    lines.append("  (:goal (and")
    lines.extend(f"    {atom_str(a)}" for a in goal)
    lines[-1] += ")))"
    return "\n".join(lines) + "\n"


def problem_text(task: Task) -> str:
    """Return ``task``'s problem (objects, init, goal) as PDDL text, sorted."""
    lines = [f"(define (problem {task.name})", f"  (:domain {task.domain_name})"]
    constants = task.domain.constants
    by_type: dict[str, list[str]] = {}
    for obj, typ in task.objects.items():
        if obj not in constants:
            by_type.setdefault(typ, []).append(obj)
    if by_type:
        typed = ":typing" in task.requirements or bool(task.types)
        lines.append("  (:objects")
        for typ in sorted(by_type):
            names = " ".join(sorted(by_type[typ]))
            lines.append(f"    {names} - {typ}" if typed else f"    {names}")
        lines.append("  )")
    lines.append("  (:init")
    lines.extend(f"    {atom_str(a)}" for a in sorted(task.init))
    lines.extend(_numeric_lines(task.numeric))
    if task.domain.has_costs:
        lines.append("    (= (total-cost) 0)")
    lines.append("  )")
    goal = " ".join([str(lit) for lit in task.goal] + _condition_text(task))
    lines.append(f"  (:goal (and {goal}))")
    if task.metric:
        lines.append("  (:metric minimize (total-cost))")
    lines.append(")")
    return "\n".join(lines) + "\n"


def _numeric_lines(values: Mapping[Atom, int]) -> Iterable[str]:
    for key in sorted(values):
        yield f"    (= {atom_str(key)} {values[key]})"


def _condition_text(task: Task) -> list[str]:
    return [] if task.goal_condition is None else [str(task.goal_condition)]
