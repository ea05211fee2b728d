"""Write problems as PDDL text: the one writer, for tasks and for generated problems.

The functions live in ``nsplan.model.text`` (so that ``Task.problem_pddl`` does not import
this package); this module is their public home in the PDDL layer.
"""

from __future__ import annotations

from nsplan.model.atoms import Atom, atom_str
from nsplan.model.task import Task
from nsplan.model.text import render_problem

__all__ = ["Atom", "atom_str", "render_problem", "write_problem"]


def write_problem(task: Task) -> str:
    """Return ``task``'s problem (objects, init, goal) as PDDL text."""
    return task.problem_pddl()
