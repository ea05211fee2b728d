"""The paper's pipeline, stage by stage: formulation, decomposition, subgoal planning, baselines."""

from nsplan.pipeline.cot import CoTExample, CoTPlanner, build_cot_example, load_cot_examples
from nsplan.pipeline.formulation import (
    FormulationExample,
    FormulationResult,
    FormulationScore,
    formulate,
    formulation_accuracy,
    formulation_example,
    synthetic_example,
)

__all__ = [
    "CoTExample",
    "CoTPlanner",
    "build_cot_example",
    "FormulationExample",
    "FormulationResult",
    "FormulationScore",
    "formulate",
    "formulation_accuracy",
    "formulation_example",
    "load_cot_examples",
    "synthetic_example",
]
