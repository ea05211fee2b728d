"""Stage 1, planning formulation: a scene (words or an image) and a goal become problem PDDL.

::

    from nsplan.formulation import formulate
    result = formulate(model, domain_text, scene=scene, goal=goal)
    result.ok, result.task, result.errors

``formulate`` holds the model loop (prompt, grammar, checks, repair rounds), ``examples``
the one-shot examples (shipped for the benchmark domains, synthetic for others), ``score``
the accuracy of a formulated problem against the true one, up to renaming of objects.
"""

from nsplan.formulation.examples import FormulationExample, formulation_example, synthetic_example
from nsplan.formulation.formulate import FormulationResult, formulate
from nsplan.formulation.score import FormulationScore, formulation_accuracy

__all__ = [
    "FormulationExample",
    "FormulationResult",
    "FormulationScore",
    "formulate",
    "formulation_accuracy",
    "formulation_example",
    "synthetic_example",
]
