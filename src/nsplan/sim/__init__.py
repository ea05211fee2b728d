"""Simulated robots in PyBullet (optional extra ``nsplan[sim]``): run a plan, judge the outcome.

::

    from nsplan.sim import simulate

    outcome = simulate(task, plan, Path("out"), video=True)
    outcome.goal_holds      # the goal holds in the facts read back from the physical world
    outcome.failure         # None, or the step at which execution failed and why

Writes scene.png (top-down camera), boxes.json (object boxes from the segmentation mask),
scene.txt (ground-truth scene description), run.mp4 (or run.gif), keyframe_*.png and
outcome.json. ``perceive(task, out_dir)`` writes only the first three, for the formulation
stage, and returns the facts read back from the initial scene. Importing this package does
not import pybullet; running a simulation does.
"""

from nsplan.sim.outcome import SimFailure, SimOutcome
from nsplan.sim.run import DEFAULT_STEP_TIME_LIMIT_S, Perception, perceive, simulate

__all__ = [
    "DEFAULT_STEP_TIME_LIMIT_S",
    "Perception",
    "SimFailure",
    "SimOutcome",
    "perceive",
    "simulate",
]
