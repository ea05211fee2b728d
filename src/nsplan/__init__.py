"""nsplan: neuro-symbolic task planning with language models and multi-level goal decomposition.

The stable surface is re-exported here; everything else is reachable through the subpackages
(``nsplan.pddl``, ``nsplan.model``, ``nsplan.planners``, ``nsplan.llm``, ``nsplan.domains``).

The re-exports are loaded on first use (PEP 562 ``__getattr__``), not at import: every
``import nsplan.x`` runs this file first, so an eager import here would make each command of
the command line load the PDDL parser and the model layer whether it needs them or not.
``from nsplan import load_task`` works as before.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the type checker sees the real names; at run time __getattr__ loads them
    from nsplan.errors import NsplanError
    from nsplan.model import Literal, Plan, PlanStep, Task, ValidationReport, parse_plan, validate
    from nsplan.pddl import load_task, parse_task

__version__ = "0.1.0"

__all__ = [
    "Literal",
    "NsplanError",
    "Plan",
    "PlanStep",
    "Task",
    "ValidationReport",
    "__version__",
    "load_task",
    "parse_plan",
    "parse_task",
    "validate",
]


def __getattr__(name: str) -> Any:
    """Import a re-exported name's module on first access, then keep the name here."""
    if name == "NsplanError":
        from nsplan import errors as module
    elif name in ("load_task", "parse_task"):
        from nsplan import pddl as module  # type: ignore[no-redef]
    elif name in __all__ and name != "__version__":
        from nsplan import model as module  # type: ignore[no-redef]
    else:
        raise AttributeError(f"module 'nsplan' has no attribute {name!r}")
    value = getattr(module, name)
    globals()[name] = value  # later lookups are ordinary attribute reads
    return value


def __dir__() -> list[str]:
    """List the lazily loaded names too, so ``dir(nsplan)`` shows the whole surface."""
    return sorted(set(globals()) | set(__all__))
