"""nsplan: neuro-symbolic task planning with language models and multi-level goal decomposition.

The stable surface is re-exported here; everything else is reachable through the subpackages
(``nsplan.pddl``, ``nsplan.model``, ``nsplan.planners``, ``nsplan.llm``, ``nsplan.domains``).
"""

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
