"""Planners behind one interface: ``solve(task, budget) -> PlanResult``.

Fast Downward (an external process) and the in-process searches (one best-first loop over
bitset states: breadth-first, greedy and weighted A*), built by name through an explicit
registry, plus the sub-problem solver the subgoal planner calls. ``FastDownwardReuse`` is
Fast Downward for sub-problems: one translation per problem, the search alone per call::

    planner = make_planner("fd", alias="lama-first")
    result = planner.solve(task, Budget(time_s=10.0, memory_mb=2048))
    if result.solved: ...
"""

from nsplan.planners.base import (
    Budget,
    ModelUsage,
    Planner,
    PlanResult,
    SolvedBy,
    Status,
    UsageMark,
    UsageSource,
)
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.fast_downward import CONFIGS as FD_CONFIGS
from nsplan.planners.fast_downward import FastDownward
from nsplan.planners.fd_reuse import FastDownwardReuse
from nsplan.planners.heuristics import FFHeuristic
from nsplan.planners.locate import locate_fast_downward
from nsplan.planners.registry import PLANNERS, make_planner
from nsplan.planners.search import BreadthFirstSearch, GreedyBestFirstSearch, WeightedAStar
from nsplan.planners.subproblem import make_subtask, solve_subproblem

__all__ = [
    "FD_CONFIGS",
    "PLANNERS",
    "BitsetTask",
    "BreadthFirstSearch",
    "Budget",
    "FFHeuristic",
    "FastDownward",
    "FastDownwardReuse",
    "GreedyBestFirstSearch",
    "ModelUsage",
    "PlanResult",
    "Planner",
    "SolvedBy",
    "Status",
    "WeightedAStar",
    "UsageMark",
    "UsageSource",
    "locate_fast_downward",
    "make_planner",
    "make_subtask",
    "solve_subproblem",
]
