"""Write problems as PDDL text, deterministically, from model values only.

This lives in the model layer, not in ``nsplan.pddl``, so that ``Task.problem_pddl`` needs
no import of the reader: the layers stay one-way (``pddl`` -> ``model``). It takes the
problem's pieces and its ``Domain``, never a ``Task``, so ``nsplan.model.task`` calls it
and is not imported back.

``nsplan.pddl.writer`` is their public home in the PDDL layer, and the benchmark generators write
through them, so there is one problem writer and one ``Atom`` type.

Output depends only on the values handed in, never on set order: the same task always gives
the same bytes (cache keys and generated benchmark files rely on it).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from collections.abc import Set as AbstractSet

from nsplan.model.atoms import Atom, Literal, atom_str
from nsplan.model.domain import Domain
from nsplan.model.formula import Condition

__all__ = ["problem_text", "render_problem"]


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


def problem_text(
    domain: Domain,
    name: str,
    objects: Mapping[str, str],
    init: AbstractSet[Atom],
    goal: Sequence[Literal],
    goal_condition: Condition | None = None,
    numeric: Mapping[Atom, int] | None = None,
    metric: bool = False,
) -> str:
    """Return a problem of ``domain`` (objects, init, goal) as PDDL text, sorted.

    ``objects`` may include the domain's constants: they are left out of ``:objects``.
    """
    lines = [f"(define (problem {name})", f"  (:domain {domain.name})"]
    constants = domain.constants
    by_type: dict[str, list[str]] = {}
    for obj, typ in objects.items():
        if obj not in constants:
            by_type.setdefault(typ, []).append(obj)
    if by_type:
        typed = ":typing" in domain.requirements or bool(domain.types)
        lines.append("  (:objects")
        for typ in sorted(by_type):
            names = " ".join(sorted(by_type[typ]))
            lines.append(f"    {names} - {typ}" if typed else f"    {names}")
        lines.append("  )")
    lines.append("  (:init")
    lines.extend(f"    {atom_str(a)}" for a in sorted(init))
    lines.extend(_numeric_lines(numeric or {}))
    if domain.has_costs:
        lines.append("    (= (total-cost) 0)")
    lines.append("  )")
    condition = [] if goal_condition is None else [str(goal_condition)]
    lines.append(f"  (:goal (and {' '.join([str(lit) for lit in goal] + condition)}))")
    if metric:
        lines.append("  (:metric minimize (total-cost))")
    lines.append(")")
    return "\n".join(lines) + "\n"


def _numeric_lines(values: Mapping[Atom, int]) -> Iterable[str]:
    for key in sorted(values):
        yield f"    (= {atom_str(key)} {values[key]})"
