"""The paper's pipeline after formulation: decomposition, subgoal planning, aggregation.

::

    from nsplan.pipeline import make_method
    planner = make_method("symbolic:decomposer=agenda")
    result = planner.solve(task, Budget(time_s=60))
    result.details["trace"], result.details["failure_stage"], result.stats["subgoals"]

Planning formulation (``formulate``: scene and goal texts, or an image, to problem PDDL) and
the CoT baseline planner (``CoTPlanner``) live beside these modules.
"""

from nsplan.pipeline.agenda import AgendaDecomposer
from nsplan.pipeline.aggregate import eliminate_actions, join_plans, validate_plan
from nsplan.pipeline.auto import AutoPlanner
from nsplan.pipeline.cot import CoTExample, CoTPlanner, build_cot_example, load_cot_examples
from nsplan.pipeline.decompose_llm import LLMDecomposer, parse_subgoal_lines
from nsplan.pipeline.decomposition import Decomposer, Decomposition, NoDecomposer
from nsplan.pipeline.examples import (
    DecompositionExample,
    PlanExample,
    build_example,
    decomposition_example,
    planning_examples,
    subgoals_from_plan,
)
from nsplan.pipeline.formulation import (
    FormulationExample,
    FormulationResult,
    FormulationScore,
    formulate,
    formulation_accuracy,
    formulation_example,
    synthetic_example,
)
from nsplan.pipeline.methods import METHODS, make_method, parse_method_spec
from nsplan.pipeline.planner import STATS_KEYS, TRACE_SCHEMA, NeuroSymbolicPlanner
from nsplan.pipeline.search import WeightedAStar

__all__ = [
    "METHODS",
    "STATS_KEYS",
    "TRACE_SCHEMA",
    "AgendaDecomposer",
    "AutoPlanner",
    "CoTExample",
    "CoTPlanner",
    "Decomposer",
    "Decomposition",
    "DecompositionExample",
    "FormulationExample",
    "FormulationResult",
    "FormulationScore",
    "LLMDecomposer",
    "NeuroSymbolicPlanner",
    "NoDecomposer",
    "PlanExample",
    "WeightedAStar",
    "build_cot_example",
    "build_example",
    "decomposition_example",
    "eliminate_actions",
    "formulate",
    "formulation_accuracy",
    "formulation_example",
    "join_plans",
    "load_cot_examples",
    "make_method",
    "parse_method_spec",
    "parse_subgoal_lines",
    "planning_examples",
    "subgoals_from_plan",
    "synthetic_example",
    "validate_plan",
]
