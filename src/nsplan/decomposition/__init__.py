"""Stage 2, subgoal generation: the goal becomes an ordered sequence of subgoals.

::

    from nsplan.decomposition import AgendaDecomposer
    decomposition = AgendaDecomposer().decompose(task, task.init, task.goal, Budget(5))
    decomposition.subgoals, decomposition.info

Every decomposer has the same signature (``base``): the language model as world model
(``llm``, paper III-B, with its one-shot ``examples``), the goal agenda of Koehler and
Hoffmann (``agenda``, no model), the agenda refined by ordered landmarks (``landmarks``, no
model) and none at all.
"""

from nsplan.decomposition.agenda import AgendaDecomposer
from nsplan.decomposition.base import Decomposer, Decomposition, NoDecomposer
from nsplan.decomposition.examples import (
    DecompositionExample,
    build_example,
    decomposition_example,
    subgoals_from_plan,
)
from nsplan.decomposition.landmarks import LandmarkDecomposer
from nsplan.decomposition.llm import LLMDecomposer, parse_subgoal_lines

__all__ = [
    "AgendaDecomposer",
    "Decomposer",
    "Decomposition",
    "DecompositionExample",
    "LLMDecomposer",
    "LandmarkDecomposer",
    "NoDecomposer",
    "build_example",
    "decomposition_example",
    "parse_subgoal_lines",
    "subgoals_from_plan",
]
