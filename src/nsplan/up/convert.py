"""Carry a unified-planning problem into nsplan as PDDL text, and plans both ways.

The one bridge is ``unified_planning.io.PDDLWriter``: it writes the problem as PDDL and
remembers how it renamed each item (PDDL names are lower-case and restricted, so ``Block A``
and ``a`` both exist in UP but not in PDDL). Plans cross by those names: an nsplan plan step
``(stack a_0 b)`` maps back through ``get_item_named`` to the UP action and objects, and a
UP plan is written with the same writer before nsplan reads it. Going through text keeps
one reader of PDDL in nsplan (its checks and errors apply to UP problems unchanged) and
needs no second model of UP's expressions here.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from unified_planning.exceptions import UPException
from unified_planning.io import PDDLWriter
from unified_planning.io.pddl_writer import ObjectsExtractor
from unified_planning.model import InstantaneousAction, Object
from unified_planning.plans import ActionInstance, SequentialPlan

from nsplan.errors import PlanFormatError
from nsplan.model import Plan, Task, parse_plan
from nsplan.pddl import parse_domain, parse_problem

__all__ = ["Translation", "translate"]


@dataclass(frozen=True, slots=True)
class Translation:
    """A UP problem as an nsplan task, with the writer that named its items.

    ``writer`` is UP's (mutable: it names items as it meets them), so a translation is used
    for one problem and its plans only.
    """

    problem: Any
    writer: Any
    task: Task

    def plan_to_up(self, plan: Plan) -> Any:
        """Return ``plan`` as a UP ``SequentialPlan`` of the problem's own actions and objects.

        Raises ``PlanFormatError`` when a step names something the writer did not write,
        which only a planner returning steps of another task could cause.
        """
        steps = []
        for step in plan.steps:
            action = self._item(step.name, InstantaneousAction, str(step))
            args = tuple(self._item(arg, Object, str(step)) for arg in step.args)
            steps.append(ActionInstance(action, args))
        return SequentialPlan(steps, self.problem.environment)

    def plan_from_up(self, plan: Any) -> Plan:
        """Return a UP ``SequentialPlan`` as an nsplan ``Plan`` in the written names.

        An action or object the problem does not have is written under a fresh name, so
        nsplan's validator reports it as an unknown action or object of that step.
        """
        return parse_plan(self.writer.get_plan(plan), "unified-planning plan")

    def _item(self, name: str, kind: type, step: str) -> Any:
        try:
            item = self.writer.get_item_named(name)
        except UPException as exc:
            raise PlanFormatError(f"plan step {step}: {name!r} is not a written name") from exc
        if not isinstance(item, kind):
            raise PlanFormatError(f"plan step {step}: {name!r} names a {type(item).__name__}")
        return item


def translate(problem: Any) -> Translation:
    """Write ``problem`` as PDDL with UP's writer and read it with nsplan's reader.

    Boolean assignments of fluent values are rewritten as conditional effects (the writer's
    ``rewrite_bool_assignments``), which nsplan reads. The reader is not strict: the writer
    leaves out ``:typing`` for hierarchical types, a requirement VAL and Fast Downward do not
    insist on either. Raises the reader's ``UnsupportedPDDLError`` or ``PDDLError`` for text
    it refuses, and UP's errors for a problem the writer cannot write. The text is the same
    under every hash seed (``_constants_in_problem_order``).
    """
    writer = PDDLWriter(problem, rewrite_bool_assignments=True)
    _constants_in_problem_order(writer, problem)
    domain_text = writer.get_domain()
    problem_text = writer.get_problem()
    domain = parse_domain(domain_text, "unified-planning domain")
    task = parse_problem(domain, problem_text, "unified-planning problem")
    return Translation(problem, writer, task)


def _constants_in_problem_order(writer: Any, problem: Any) -> None:
    """Make ``writer`` list (and so name) the domain's constants in the problem's order.

    UP 1.3.0's writer keeps each type's constants in a set, so their order in the text, the
    names given to clashing ones (``a`` or ``a_0``) and with them nsplan's grounding order
    and tie-breaking would follow the hash seed. It collects them before writing when
    none are there yet; collecting them here first (its own ``_populate_domain_objects``)
    into ordered sets leaves it the same contents in one order.
    """
    rank = {obj: i for i, obj in enumerate(problem.all_objects)}
    writer._populate_domain_objects(ObjectsExtractor())
    ordered = _ByType(rank)
    for typ, objects in writer.domain_objects.items():
        ordered[typ] = _InOrder(objects, rank)
    writer.domain_objects = ordered


class _InOrder(set[Any]):
    """A set of objects that iterates in the problem's order (by name after it)."""

    def __init__(self, items: Any, rank: dict[Any, int]) -> None:
        super().__init__(items)
        self._rank = rank

    def __iter__(self) -> Iterator[Any]:
        key = self._rank
        return iter(sorted(set.__iter__(self), key=lambda o: (key.get(o, len(key)), o.name)))


class _ByType(dict[Any, _InOrder]):
    """Constants by type; a type the writer adds later (a cost's constants) is ordered too."""

    def __init__(self, rank: dict[Any, int]) -> None:
        super().__init__()
        self._rank = rank

    def setdefault(self, key: Any, default: Any = None) -> _InOrder:
        if key not in self:
            self[key] = _InOrder((), self._rank)
        return self[key]
