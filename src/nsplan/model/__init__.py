"""The grounded planning model: atoms, states, actions, tasks, plans and validation."""

from nsplan.model.actions import ConditionalEffect, GroundAction
from nsplan.model.atoms import Atom, Literal, State, atom, atom_str, holds_all
from nsplan.model.domain import Domain
from nsplan.model.formula import Condition, Formula
from nsplan.model.grounding import SuccessorGenerator
from nsplan.model.identity import content_hash, problem_hash
from nsplan.model.plan import Plan, PlanStep, format_plan, parse_plan, read_plan, write_plan
from nsplan.model.schema import ActionSchema, AtomTemplate, EffectTemplate, Parameter
from nsplan.model.task import Task
from nsplan.model.validate import FailureKind, StepFailure, ValidationReport, validate

__all__ = [
    "ActionSchema",
    "Atom",
    "AtomTemplate",
    "Condition",
    "ConditionalEffect",
    "Domain",
    "EffectTemplate",
    "FailureKind",
    "Formula",
    "GroundAction",
    "Literal",
    "Parameter",
    "Plan",
    "PlanStep",
    "State",
    "StepFailure",
    "SuccessorGenerator",
    "Task",
    "ValidationReport",
    "atom",
    "atom_str",
    "content_hash",
    "format_plan",
    "holds_all",
    "parse_plan",
    "problem_hash",
    "read_plan",
    "validate",
    "write_plan",
]
