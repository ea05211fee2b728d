"""Minimal plan lengths for small generated problems, from an optimal planner.

The generators guarantee solvability but not a plan length; an optimal planner gives the
length, yet its cost grows exponentially with ``n``. So the planner is only asked for sizes
up to a bound (the domain's ``optimal_max_n`` unless overridden) and within a time limit;
otherwise, or when it does not prove optimality in time, the length is ``None`` (``null`` in
the records), never a guess.
"""

from __future__ import annotations

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem
from nsplan.domains.sweep import LengthFn
from nsplan.pddl import parse_task
from nsplan.planners.base import Budget, Planner, Status


def optimal_lengths(planner: Planner, time_s: float = 10.0, max_n: int | None = None) -> LengthFn:
    """Make a ``LengthFn`` that solves small problems optimally with ``planner``.

    ``planner`` must be an optimal planner (e.g. Fast Downward ``seq-opt-lmcut``); only a
    result with status ``SOLVED_OPTIMAL`` counts, so a satisficing plan can never be
    recorded as minimal.
    """
    budget = Budget(time_s=time_s)

    def length(domain: BenchmarkDomain, problem: GeneratedProblem) -> int | None:
        limit = domain.optimal_max_n if max_n is None else max_n
        if problem.n > limit:
            return None
        task = parse_task(domain.domain_pddl, problem.problem_pddl, problem_source=problem.name)
        result = planner.solve(task, budget)
        if result.status is Status.SOLVED_OPTIMAL and result.plan is not None:
            return len(result.plan)
        return None

    return length
