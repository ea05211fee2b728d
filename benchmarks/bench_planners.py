"""Print the planner speed figures README quotes.

1. Sub-problem overhead: what a ``solve_subproblem`` call with Fast Downward costs beyond
   the time Fast Downward itself reports ("Planner time", CPU seconds of its driver,
   translator and search). The subgoal planner makes one such call per subgoal.
2. ``lama-first`` versus ``seq-opt-fdss-1`` on random blocksworld problems of growing size.
3. The process runner's own cost per program start (``/bin/true``): plain
   ``subprocess.run``, the runner without its guardian, with it (the default: one more
   ``/bin/sh``), and with the parent-death signal (a ``preexec_fn``, so fork, not vfork).

Run: ``.venv/bin/python benchmarks/bench_planners.py [--quick | --overhead-only]``. Figures
depend on the machine and its load; the script prints what it ran on.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nsplan.domains import get_domain
from nsplan.model import Task, validate
from nsplan.pddl import parse_task
from nsplan.planners import (
    BreadthFirstSearch,
    Budget,
    FastDownward,
    PlanResult,
    make_subtask,
    solve_subproblem,
)


def blocksworld(n: int, seed: int) -> Task:
    """A random ``n``-block task of the classic IPC-2000 blocksworld (nsplan.domains)."""
    domain = get_domain("blocksworld")
    return parse_task(domain.domain_pddl, domain.generate(n, seed).problem_pddl)


def random_subproblems(task: Task, count: int, seed: int) -> list[tuple[frozenset, tuple]]:
    """States from random walks, each with a subgoal of one or two of the task's goal atoms."""
    rng = random.Random(seed)
    succ = task.successor_generator()
    out = []
    while len(out) < count:
        state = task.init
        for _ in range(rng.randint(0, 30)):
            state = rng.choice(succ.applicable(state)).apply(state)
        unmet = [g for g in task.goal if not g.holds(state)]
        if unmet:
            goal = tuple(rng.sample(unmet, min(len(unmet), rng.randint(1, 2))))
            out.append((state, goal))
    return out


def _bare_driver_run(fd: FastDownward, task: Task, state: frozenset, goal: tuple) -> float:
    """Time the same driver command run bare: what any caller of Fast Downward pays."""
    with tempfile.TemporaryDirectory(prefix="nsplan-bench-") as tmp:
        (Path(tmp) / "domain.pddl").write_text(task.domain_pddl)
        (Path(tmp) / "problem.pddl").write_text(make_subtask(task, state, goal).problem_pddl())
        cmd = [sys.executable, str(fd.driver), "--overall-time-limit", "31s"]
        cmd += ["--alias", "lama-first", "domain.pddl", "problem.pddl"]
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def bench_overhead(calls: int) -> None:
    print(f"## Sub-problem overhead (blocksworld, 8 blocks, {calls} sub-problems, lama-first)")
    task = blocksworld(8, seed=11)
    subs = random_subproblems(task, calls, seed=5)
    fd = FastDownward("lama-first")
    budget = Budget(time_s=30.0)
    solve_subproblem(fd, task, *subs[0], budget)  # warm the file cache
    walls, fd_times, builds, overheads, bare = [], [], [], [], []
    for i, (state, goal) in enumerate(subs):
        # Alternate which goes first, so drifting machine load hits both alike.
        for which in ("nsplan", "bare") if i % 2 == 0 else ("bare", "nsplan"):
            if which == "bare":
                bare.append(_bare_driver_run(fd, task, state, goal))
                continue
            r = solve_subproblem(fd, task, state, goal, budget)
            assert r.solved and r.plan is not None, r.message
            assert validate(make_subtask(task, state, goal), r.plan).valid
            assert r.planner_time_s is not None
            walls.append(r.wall_time_s)
            fd_times.append(r.planner_time_s)
            builds.append(r.stats["subproblem_build_s"])
            overheads.append(r.wall_time_s - r.planner_time_s)
    t0 = time.perf_counter()
    for state, goal in subs:
        make_subtask(task, state, goal).problem_pddl()
    pddl_ms = (time.perf_counter() - t0) / len(subs) * 1e3
    t0 = time.perf_counter()
    for _ in range(len(subs)):
        with tempfile.TemporaryDirectory(prefix="nsplan-bench-") as tmp:
            (Path(tmp) / "domain.pddl").write_text(task.domain_pddl)
            (Path(tmp) / "problem.pddl").write_text(task.problem_pddl())
    tmp_ms = (time.perf_counter() - t0) / len(subs) * 1e3
    bfs_walls = [
        solve_subproblem(BreadthFirstSearch(), task, s, g, budget).wall_time_s for s, g in subs
    ]

    def row(name: str, xs: list[float]) -> None:
        print(
            f"  {name:<34} median {statistics.median(xs) * 1e3:8.2f} ms   "
            f"mean {statistics.mean(xs) * 1e3:8.2f} ms   p90 {pct(xs, 0.9) * 1e3:8.2f} ms"
        )

    row("wall time per call (nsplan)", walls)
    row("Fast Downward's own 'Planner time'", fd_times)
    row("overhead = wall - planner time", overheads)
    row("bare driver run, same command", bare)
    row("nsplan's own share = wall - bare", [w - b for w, b in zip(walls, bare, strict=True)])
    row("  of which: building the sub-task", builds)
    print(f"  {'  of which: writing problem PDDL':<34} mean {pddl_ms:7.2f} ms")
    print(f"  {'  of which: temp dir + 2 files':<34} mean {tmp_ms:7.2f} ms")
    row("same sub-problems, in-process BFS", bfs_walls)
    print()


def bench_runner(calls: int, ballast_mb: int = 0) -> None:
    """Time program starts; ``ballast_mb`` of touched memory stands in for a loaded model
    (fork copies the page tables of all of it, vfork none)."""
    try:
        from nsplan.external.process import run_process
    except ImportError:  # a checkout from before the runner existed
        print("## Process runner: not in this checkout\n")
        return
    ballast = bytearray(ballast_mb << 20)
    for i in range(0, len(ballast), 4096):
        ballast[i] = 1
    print(
        f"## Process runner cost per program start (/bin/true, {calls} calls each, "
        f"{ballast_mb} MB of extra memory in nsplan)"
    )
    with tempfile.TemporaryDirectory(prefix="nsplan-bench-") as tmp:
        variants = {
            "subprocess.run (vfork, no guard)": lambda: subprocess.run(["/bin/true"], cwd=tmp),
            "run_process(die_with_parent=False)": lambda: run_process(
                ["/bin/true"], cwd=tmp, timeout_s=10, die_with_parent=False
            ),
            "run_process() (guardian: the default)": lambda: run_process(
                ["/bin/true"], cwd=tmp, timeout_s=10
            ),
            "run_process(parent_death_signal=True)": lambda: run_process(
                ["/bin/true"], cwd=tmp, timeout_s=10, parent_death_signal=True
            ),
        }
        times: dict[str, list[float]] = {name: [] for name in variants}
        cpu: dict[str, float] = dict.fromkeys(variants, 0.0)
        for _ in range(calls):
            for name, call in variants.items():  # interleaved: load drift hits all alike
                c0 = _cpu_s()
                t0 = time.perf_counter()
                call()
                times[name].append(time.perf_counter() - t0)
                cpu[name] += _cpu_s() - c0
    for name, xs in times.items():
        print(
            f"  {name:<38} wall median {statistics.median(xs) * 1e3:6.2f} ms   "
            f"p90 {pct(xs, 0.9) * 1e3:6.2f} ms   CPU (nsplan + children) "
            f"{cpu[name] / calls * 1e3:5.2f} ms"
        )
    print()


def _cpu_s() -> float:
    """CPU seconds of this process and its reaped children: unlike wall time, load-free."""
    import resource

    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def bench_runner_on_fd(calls: int) -> None:
    """The same Fast Downward command, paired per sub-problem: bare ``subprocess.run``
    versus the runner without and with its guardian. Pairing cancels most load drift."""
    try:
        from nsplan.external.process import run_process
    except ImportError:
        return
    print(f"## Runner on real Fast Downward calls ({calls} sub-problems, paired, lama-first)")
    task = blocksworld(8, seed=11)
    fd = FastDownward("lama-first")
    cmd = [sys.executable, str(fd.driver), "--overall-time-limit", "31s"]
    cmd += ["--alias", "lama-first", "domain.pddl", "problem.pddl"]
    names = ("bare subprocess.run", "run_process(die_with_parent=False)", "run_process()")
    times: dict[str, list[float]] = {name: [] for name in names}
    for i, (state, goal) in enumerate(random_subproblems(task, calls, seed=5)):
        with tempfile.TemporaryDirectory(prefix="nsplan-bench-") as tmp:
            (Path(tmp) / "domain.pddl").write_text(task.domain_pddl)
            (Path(tmp) / "problem.pddl").write_text(make_subtask(task, state, goal).problem_pddl())
            order = names if i % 2 == 0 else names[::-1]
            for name in order:
                t0 = time.perf_counter()
                if name == names[0]:
                    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
                    subprocess.run(cmd, cwd=tmp, check=False, **quiet)  # type: ignore[call-overload]
                else:
                    run_process(cmd, cwd=tmp, timeout_s=30, die_with_parent=name == names[2])
                times[name].append(time.perf_counter() - t0)
    bare = times[names[0]]
    for name in names:
        xs = times[name]
        extra = [x - b for x, b in zip(xs, bare, strict=True)]
        print(
            f"  {name:<36} median {statistics.median(xs) * 1e3:8.2f} ms   "
            f"paired extra over bare: median {statistics.median(extra) * 1e3:6.2f} ms"
        )
    print()


def bench_configs(sizes: list[int], seeds: int, opt_budget: float, opt_max: int) -> None:
    print(
        f"## lama-first vs seq-opt-fdss-1 on random blocksworld ({seeds} seeds per size; "
        f"fdss-1 budget {opt_budget:g} s, run up to {opt_max} blocks)"
    )
    print(
        f"  {'blocks':>6}  {'lama-first median/max':>22}  {'fdss-1 median/max':>19}  "
        f"{'fdss-1 solved':>13}  {'mean length lama/fdss-1':>23}"
    )
    lama = FastDownward("lama-first")
    opt = FastDownward("seq-opt-fdss-1")
    for n in sizes:
        lama_runs: list[PlanResult] = []
        opt_runs: list[PlanResult] = []
        for seed in range(seeds):
            task = blocksworld(n, seed=100 * n + seed)
            r = lama.solve(task, Budget(60.0))
            assert r.plan is not None and validate(task, r.plan).valid, r.message
            lama_runs.append(r)
            if n <= opt_max:
                o = opt.solve(task, Budget(opt_budget))
                if o.plan is not None:
                    assert validate(task, o.plan).valid
                    assert len(o.plan) <= len(r.plan)
                opt_runs.append(o)
        lama_t = [r.wall_time_s for r in lama_runs]
        cells = f"{statistics.median(lama_t):9.2f}s / {max(lama_t):7.2f}s"
        if opt_runs:
            opt_t = [o.wall_time_s for o in opt_runs]
            both = [(r, o) for r, o in zip(lama_runs, opt_runs, strict=True) if o.plan]
            failed = sorted({o.status.value for o in opt_runs if not o.solved})
            solved = f"{len(both)}/{len(opt_runs)}" + (f" ({', '.join(failed)})" if failed else "")
            lengths = "-"
            if both:
                ll = statistics.mean(len(r.plan or ()) for r, _ in both)
                ol = statistics.mean(len(o.plan or ()) for _, o in both)
                lengths = f"{ll:.1f} / {ol:.1f}"
            cells += f"  {statistics.median(opt_t):7.2f}s / {max(opt_t):7.2f}s"
            cells += f"  {solved:>13}  {lengths:>23}"
        else:
            ll = statistics.mean(len(r.plan or ()) for r in lama_runs)
            cells += f"  {'not run':>19}  {'-':>13}  {f'{ll:.1f} / -':>23}"
        print(f"  {n:>6}  {cells}")
    print()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls and sizes")
    parser.add_argument(
        "--overhead-only", action="store_true", help="only the per-call overhead sections"
    )
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# nsplan planner benchmarks: Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs, load average {load:.2f}, Fast Downward from "
        f"{FastDownward().driver.parent.parent.name}"
    )
    print()
    if args.overhead_only:
        bench_overhead(calls=40)
        bench_runner_on_fd(calls=30)
        bench_runner(calls=100)
        bench_runner(calls=50, ballast_mb=500)
    elif args.quick:
        bench_overhead(calls=10)
        bench_runner(calls=20)
        bench_configs([4, 6, 8], seeds=2, opt_budget=20.0, opt_max=8)
    else:
        bench_overhead(calls=40)
        bench_runner_on_fd(calls=30)
        bench_runner(calls=100)
        bench_runner(calls=50, ballast_mb=500)
        bench_configs([4, 6, 8, 10, 12, 15, 20, 30, 40], seeds=3, opt_budget=30.0, opt_max=20)
    return 0


if __name__ == "__main__":
    sys.exit(main())
