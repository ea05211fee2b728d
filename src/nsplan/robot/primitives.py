"""Robot primitives and the rules that turn each plan action into one primitive call.

A ``PrimitiveSet`` is the whole contract between a plan and a robot: the primitives a robot
program may call (their names and parameters, shown to the language model and to the reader
of the program), and one ``ActionRule`` per action schema that says which call replays that
action. Because every plan step maps to exactly one call, "the program replays the plan" is
a plain element-wise comparison of two call lists, which the checker can report line by line.
"""

from __future__ import annotations

import keyword
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeAlias

from nsplan.model import Plan, PlanStep, Task

#: One primitive call: the primitive's name and its object arguments.
Call: TypeAlias = tuple[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class Primitive:
    """A high-level robot action a program may call, e.g. ``place(block, target)``."""

    name: str
    params: tuple[str, ...]
    doc: str = ""

    def signature(self) -> str:
        """Write the primitive as a Python call signature: ``place(block, target)``."""
        return f"{self.name}({', '.join(self.params)})"


@dataclass(frozen=True, slots=True)
class ActionRule:
    """How one action schema becomes a call: the primitive and where its arguments come from.

    Each entry of ``args`` is either an ``int`` (the index of the action's argument) or a
    ``str`` literal such as ``"table"`` (a location the domain leaves implicit).
    """

    primitive: str
    args: tuple[int | str, ...]

    def call(self, step: PlanStep) -> Call:
        """Return the call that replays ``step``."""
        return (self.primitive, tuple(a if isinstance(a, str) else step.args[a] for a in self.args))


@dataclass(frozen=True, slots=True)
class PrimitiveSet:
    """The primitives of one domain and the rule that maps each action schema onto them.

    ``name`` is ``"generic"`` or the recognised domain (``"blocksworld-new"``...); ``literals``
    are the non-object names a call may use (``"table"``).
    """

    name: str
    primitives: tuple[Primitive, ...]
    rules: Mapping[str, ActionRule]
    literals: tuple[str, ...] = ()

    def get(self, name: str) -> Primitive | None:
        """Return the primitive called ``name``, or None."""
        for prim in self.primitives:
            if prim.name == name:
                return prim
        return None

    def expected_calls(self, plan: Plan) -> tuple[Call, ...]:
        """Return the call list that replays ``plan`` step by step.

        A step whose action has no rule raises ``KeyError``; callers translate validated
        plans, whose actions all belong to the task's schemas.
        """
        return tuple(self.rules[step.name].call(step) for step in plan.steps)

    def to_record(self) -> dict[str, Any]:
        """Return the primitives and rules as JSON-able data."""
        return {
            "name": self.name,
            "primitives": [p.signature() for p in self.primitives],
            "rules": {a: [r.primitive, list(r.args)] for a, r in sorted(self.rules.items())},
            "literals": list(self.literals),
        }


def python_name(action: str) -> str:
    """Turn a PDDL name into a Python identifier: ``pick-up`` -> ``pick_up``, ``if`` -> ``if_``."""
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in action)
    if not name or name[0].isdigit():
        name = f"a_{name}"
    return f"{name}_" if keyword.iskeyword(name) else name


def generic_primitives(task: Task) -> PrimitiveSet:
    """Build one primitive per action schema, taking every parameter, for any domain."""
    prims: list[Primitive] = []
    rules: dict[str, ActionRule] = {}
    for name in sorted(task.schemas):
        schema = task.schemas[name]
        params = tuple(python_name(p.name.lstrip("?")) for p in schema.params)
        prim = python_name(name)
        while any(p.name == prim for p in prims):  # pick-up and pick_up in one domain
            prim = f"{prim}_"
        prims.append(Primitive(prim, params, f"the action ({name} ...)"))
        rules[name] = ActionRule(prim, tuple(range(schema.arity)))
    return PrimitiveSet("generic", tuple(prims), rules)
