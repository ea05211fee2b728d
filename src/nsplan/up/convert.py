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

from dataclasses import dataclass
from typing import Any

from unified_planning.exceptions import UPException
from unified_planning.io import PDDLWriter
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
    it refuses, and UP's errors for a problem the writer cannot write.
    """
    writer = PDDLWriter(problem, rewrite_bool_assignments=True)
    domain_text = writer.get_domain()
    problem_text = writer.get_problem()
    domain = parse_domain(domain_text, "unified-planning domain")
    task = parse_problem(domain, problem_text, "unified-planning problem")
    return Translation(problem, writer, task)
