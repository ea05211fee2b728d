"""The paper's language-model baseline: the CoT LLM planner writes the whole plan at once.

The other baselines are planners too: Fast Downward alone (``make_method("fd")``) and MCTS
without decomposition (``make_method("mcts-nodecomp")``).
"""

from nsplan.baselines.cot import CoTExample, CoTPlanner, build_cot_example, load_cot_examples

__all__ = ["CoTExample", "CoTPlanner", "build_cot_example", "load_cot_examples"]
