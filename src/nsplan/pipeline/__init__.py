"""Stages 3 and 4: plan each subgoal from the reached state, then join and validate.

::

    from nsplan.pipeline import make_method
    planner = make_method("symbolic:decomposer=agenda")
    result = planner.solve(task, Budget(time_s=60))
    result.details["trace"], result.failure_stage, result.usage, result.stats["subgoals"]

``planner`` is the method as a planner (``NeuroSymbolicPlanner``), ``subgoals`` its subgoal
loop, ``trace`` the run's bookkeeping and trace, ``aggregate`` joins, shortens and
validates the sub-plans, ``auto`` picks a subgoal planner per sub-problem, and ``methods``
is the registry that assembles whole methods (the paper's and the baselines) from a spec.
Formulation and decomposition, the stages before, are ``nsplan.formulation`` and
``nsplan.decomposition``; the CoT baseline is ``nsplan.baselines``.
"""

from nsplan.pipeline.aggregate import eliminate_actions, join_plans, validate_plan
from nsplan.pipeline.auto import AutoPlanner
from nsplan.pipeline.methods import METHODS, make_method, parse_method_spec
from nsplan.pipeline.planner import STATS_KEYS, TRACE_SCHEMA, NeuroSymbolicPlanner

__all__ = [
    "METHODS",
    "STATS_KEYS",
    "TRACE_SCHEMA",
    "AutoPlanner",
    "NeuroSymbolicPlanner",
    "eliminate_actions",
    "join_plans",
    "make_method",
    "parse_method_spec",
    "validate_plan",
]
