"""Time the simulator on a 6-block Blocksworld-new plan from Fast Downward, rendering off and on.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--out DIR] [--key-frame PNG]`` (prints the
figures README quotes). Generates problem n=6 (seed 0, index 0) with ``nsplan.domains``,
plans it with Fast Downward (lama-first), simulates it twice (``video=False``, then the
default video), checks that outcome.json says the goal holds, and copies the run's middle
key frame to ``--key-frame`` when given.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from nsplan.domains import get_domain
from nsplan.pddl import parse_task
from nsplan.planners import Budget, make_planner
from nsplan.sim import simulate


def main() -> None:
    """Plan, simulate with and without rendering, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/bench_sim", help="output directory")
    parser.add_argument("--key-frame", help="copy a key frame PNG here (e.g. docs/images/...)")
    args = parser.parse_args()
    out = Path(args.out)
    domain = get_domain("blocksworld-new")
    problem = domain.generate(n=6, seed=0, index=0)
    task = parse_task(domain.domain_pddl, problem.problem_pddl)
    started = time.perf_counter()
    result = make_planner("fd").solve(task, Budget(time_s=120.0))
    if result.plan is None:
        raise SystemExit(f"Fast Downward did not solve {problem.name}: {result.status.value}")
    print(
        f"{problem.name}: Fast Downward plan of {len(result.plan)} steps in "
        f"{time.perf_counter() - started:.2f} s"
    )
    for video in (False, True):
        run_dir = out / ("video" if video else "no-video")
        outcome = simulate(task, result.plan, run_dir, video=video)
        record = json.loads((run_dir / "outcome.json").read_text(encoding="utf-8"))
        if not record["goal_holds"]:
            raise SystemExit(f"goal does not hold: {record['failure']} {record['unmet_goals']}")
        per_step = outcome.sim_time_s / outcome.steps_executed
        print(
            f"rendering {'on ' if video else 'off'}: {outcome.steps_executed} primitives, "
            f"{outcome.sim_time_s:.1f} s simulated ({per_step:.2f} s per primitive), "
            f"wall {outcome.wall_time_s:.1f} s ({outcome.wall_time_s / outcome.steps_executed:.2f}"
            f" s per primitive), {outcome.frames} frames, goal holds: {record['goal_holds']}"
        )
        if video and args.key_frame:
            shutil.copyfile(run_dir / "keyframe_3.png", args.key_frame)
            print(f"key frame copied to {args.key_frame}")


if __name__ == "__main__":
    main()
