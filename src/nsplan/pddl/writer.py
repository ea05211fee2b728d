"""Write a task's problem back to PDDL text, for external planners and for saving sub-problems.

Output is deterministic (objects grouped by type and sorted, facts sorted) so that the same
task always gives byte-identical text: cache keys and generated benchmark files rely on it.
"""

from __future__ import annotations

from nsplan.model.atoms import atom_str
from nsplan.model.task import Task


def write_problem(task: Task) -> str:
    """Return ``task``'s problem (objects, init, goal) as PDDL text."""
    lines = [f"(define (problem {task.name})", f"  (:domain {task.domain_name})"]
    by_type: dict[str, list[str]] = {}
    for obj, typ in task.objects.items():
        if obj not in task.constants:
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
    if any(s.cost != 1 for s in task.schemas.values()) or ":action-costs" in task.requirements:
        lines.append("    (= (total-cost) 0)")
    lines.append("  )")
    goal = " ".join(str(lit) for lit in task.goal)
    lines.append(f"  (:goal (and {goal}))")
    if ":action-costs" in task.requirements:
        lines.append("  (:metric minimize (total-cost))")
    lines.append(")")
    return "\n".join(lines) + "\n"
