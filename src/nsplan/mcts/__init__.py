"""The MCTS LLM subgoal planner of the paper (sec. IV-B): sample, coalesce, search.

::

    from nsplan.mcts import MCTSPlanner, PlanExample

    planner = MCTSPlanner(model, examples=[PlanExample(state, goal, plan)], ns=5)
    result = planner.solve(subtask, Budget(time_s=60))
    result.by_model, result.fallback, result.usage

The parts are separate so each can be tested and timed alone: ``examples`` (in-context
sub-problems), ``sampling`` (prompt, plans and action weights), ``stepwise`` (sampling one
line at a time among the applicable actions: ``constrain="applicable"``, beyond the paper),
``tree`` (the precondition-checked state tree), ``search`` (MCTS on the fixed tree),
``render`` (DOT/SVG/PNG pictures), ``rounds`` (the sample-build-search rounds) and
``planner`` (the Planner).
"""

from nsplan.mcts.examples import planning_examples
from nsplan.mcts.planner import CONSTRAIN_MODES, DEFAULT_TEMPERATURE, SAMPLING_STAGE, MCTSPlanner
from nsplan.mcts.render import render_images, tree_dot, write_tree
from nsplan.mcts.sampling import (
    PROMPT_VERSION,
    PlanExample,
    SampledPlan,
    SampledStep,
    adapter_prompt,
    domain_summary,
    parse_samples,
    plan_prompt,
)
from nsplan.mcts.search import EXPLORATION, SearchOutcome, SearchResult, mcts_search, rollout, ucb1
from nsplan.mcts.tree import (
    DroppedAction,
    DropReason,
    StateTree,
    TreeEdge,
    TreeNode,
    build_tree,
    state_difference,
)

__all__ = [
    "CONSTRAIN_MODES",
    "DEFAULT_TEMPERATURE",
    "EXPLORATION",
    "PROMPT_VERSION",
    "SAMPLING_STAGE",
    "DropReason",
    "DroppedAction",
    "MCTSPlanner",
    "PlanExample",
    "SampledPlan",
    "SampledStep",
    "adapter_prompt",
    "SearchOutcome",
    "SearchResult",
    "StateTree",
    "TreeEdge",
    "TreeNode",
    "build_tree",
    "domain_summary",
    "mcts_search",
    "parse_samples",
    "plan_prompt",
    "planning_examples",
    "render_images",
    "rollout",
    "state_difference",
    "tree_dot",
    "ucb1",
    "write_tree",
]
