"""In-context planning examples for the MCTS LLM planner: solved sub-problems of the domain.

They are cut from the domain's decomposition example (shipped for the benchmark domains,
built from the task otherwise) at its subgoals, so each is a sub-problem like the ones the
planner is asked to solve.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from nsplan.decomposition.examples import decomposition_example, subgoals_from_plan
from nsplan.mcts.sampling import PlanExample
from nsplan.model import Plan
from nsplan.pddl import parse_problem

if TYPE_CHECKING:
    from nsplan.model import Task

__all__ = ["planning_examples"]


def planning_examples(task: Task, k: int = 3, seed: int = 0) -> tuple[PlanExample, ...]:
    """Return up to ``k`` (state, subgoal, sub-plan) examples for the task's domain.

    Cut from the decomposition example's plan at its subgoals, so each is a sub-problem
    like the ones the MCTS planner is asked to solve.
    """
    ex = decomposition_example(task, seed)
    solved = parse_problem(task.domain, ex.problem_pddl)  # the task's domain, parsed once
    plan = Plan.of(ex.plan)
    subgoals = subgoals_from_plan(solved, plan)
    out: list[PlanExample] = []
    state = solved.init
    steps: list[Any] = []
    remaining = list(subgoals)
    seg_start = state
    for step in plan:
        state = solved.ground(step.name, step.args).apply(state)
        steps.append(step)
        if remaining and all(lit.holds(state) for lit in remaining[0]):
            out.append(PlanExample(seg_start, tuple(remaining.pop(0)), Plan(tuple(steps))))
            steps, seg_start = [], state
    return tuple(out[:k])
