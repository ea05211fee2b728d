"""The Symbolic LLM planner (no model: the goal agenda) against Fast Downward, per domain and n.

For each generated problem (held-out seeds: not the seeds the methods were tuned on) every
method runs as a whole process would see it (``make_method(...).solve``, wall time), every
plan is validated, and the table compares:

- success (validated plans) and median wall time per method;
- plan length against the best known plan of the problem: the shortest of every method's
  plans and a reference run of ``seq-sat-lama-2011`` (anytime LAMA, ``--reference-time``
  seconds; 0 skips it);
- where ``seq-opt-fdss-1`` finishes (``--fdss-max-n``), the length against its optimum and
  the speed-up over it.

It also says how many distinct problems (by content) each cell rests on.

    PYTHONPATH=src python benchmarks/bench_symbolic_vs_fd.py --ns 6,10 --problems 5 \\
        --seed 2026 --reference-time 60

``--ipc DIR`` instead runs the nsplan methods and lama-first on IPC problem files (DIR holds
``domain.pddl`` and ``prob*.pddl``, e.g. classical-domains' ``blocks`` or ``gripper``,
fetched beforehand; ``--ipc-glob`` picks the files) and compares each plan with lama-first's:

    PYTHONPATH=src python benchmarks/bench_symbolic_vs_fd.py \\
        --ipc classical-domains/classical/blocks --ipc-glob 'probBLOCKS-*.pddl'
"""

from __future__ import annotations

import argparse
import re
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

from nsplan.domains import get_domain
from nsplan.errors import NsplanError
from nsplan.model import Task, problem_hash, validate
from nsplan.pddl import parse_task
from nsplan.pipeline import make_method
from nsplan.planners import Budget

DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")
NSPLAN = "symbolic:decomposer=agenda"
LAMA_FIRST = "fd:alias=lama-first"
FDSS = "fd:alias=seq-opt-fdss-1"
REFERENCE = "fd:alias=seq-sat-lama-2011"


@dataclass
class _Runs:
    """One method's results on the problems of one (domain, n): length or None, seconds."""

    lengths: list[int | None] = field(default_factory=list)
    times: list[float] = field(default_factory=list)


def _run(spec: str, tasks: list[Task], time_s: float) -> _Runs:
    planner = make_method(spec)
    runs = _Runs()
    for task in tasks:
        start = time.perf_counter()
        result = planner.solve(task, Budget(time_s=time_s))
        runs.times.append(time.perf_counter() - start)
        valid = result.plan is not None and validate(task, result.plan).valid
        runs.lengths.append(len(result.plan) if valid and result.plan is not None else None)
    return runs


def _ratios(got: list[int | None], best: list[int | None]) -> list[float]:
    return [g / b for g, b in zip(got, best, strict=True) if g is not None and b]


def _cell(values: list[float], fmt: str = "{:.2f}") -> str:
    return fmt.format(statistics.median(values)) if values else "-"


def _row(dname: str, n: int, spec: str, runs: _Runs, best: list[int | None], extra: str) -> str:
    solved = [x for x in runs.lengths if x is not None]
    ratios = _ratios(runs.lengths, best)
    worst = f"{max(ratios):.2f}" if ratios else "-"
    return (
        f"| {dname} | {n} | {spec} | {len(solved)}/{len(runs.lengths)} | "
        f"{_cell(runs.times)} | {_cell([float(x) for x in solved], '{:g}')} | "
        f"{_cell(ratios)} | {worst} | {extra} |"
    )


def _size(args: argparse.Namespace, dname: str, n: int) -> list[str]:
    dom = get_domain(dname)
    tasks = [
        parse_task(dom.domain_pddl, dom.generate(n, args.seed, i).problem_pddl)
        for i in range(args.problems)
    ]
    distinct = len({problem_hash(t) for t in tasks})
    methods = [*args.methods.split(";"), LAMA_FIRST]
    with_fdss = n <= args.fdss_max_n
    if with_fdss:
        methods.append(FDSS)
    runs = {spec: _run(spec, tasks, args.time_limit) for spec in dict.fromkeys(methods)}
    if args.reference_time > 0:
        runs[REFERENCE] = _run(REFERENCE, tasks, args.reference_time)
    best = [
        min((r.lengths[i] for r in runs.values() if r.lengths[i] is not None), default=None)
        for i in range(len(tasks))
    ]
    rows = []
    for spec, r in runs.items():
        extra = f"{distinct} distinct"
        if with_fdss and spec != FDSS:
            optimum = _ratios(r.lengths, runs[FDSS].lengths)
            fdss_s = statistics.median(runs[FDSS].times)
            own_s = statistics.median(r.times)
            speed = f"{fdss_s / own_s:.1f}x" if own_s > 0 else "-"
            worst_opt = f"{max(optimum):.2f}" if optimum else "-"
            extra += f"; vs fdss optimum: worst {worst_opt}, {speed} faster"
        rows.append(_row(dname, n, spec, r, best, extra))
    return rows


def _natural(path: Path) -> list[object]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def _ipc(args: argparse.Namespace) -> None:
    """Compare each nsplan method with lama-first on every IPC problem file of a folder."""
    folder = Path(args.ipc)
    domain_text = (folder / "domain.pddl").read_text()
    files, tasks = [], []
    found = {f for pattern in args.ipc_glob.split(",") for f in folder.glob(pattern)}
    for f in sorted(found, key=_natural):
        try:
            tasks.append(parse_task(domain_text, f.read_text()))
            files.append(f)
        except NsplanError as exc:  # e.g. a typed problem beside the untyped domain
            print(f"skipped {f.name}: not a problem of {folder / 'domain.pddl'}: {exc}")
    distinct = len({problem_hash(t) for t in tasks})
    runs = {
        spec: _run(spec, tasks, args.time_limit)
        for spec in dict.fromkeys([*args.methods.split(";"), LAMA_FIRST])
    }
    lama = runs[LAMA_FIRST].lengths
    print(f"{folder.name}: {len(files)} files ({args.ipc_glob}), {distinct} distinct problems")
    print(
        "| method | validated | median time s | total time s | total length | "
        "no longer than lama-first | longer (worst ratio) |"
    )
    print("|---|---|---|---|---|---|---|")
    for spec, r in runs.items():
        solved = [x for x in r.lengths if x is not None]
        both = [(f, g, b) for f, g, b in zip(files, r.lengths, lama, strict=True) if g and b]
        pairs = [(g, b) for _, g, b in both]
        longer = [(f, g / b) for f, g, b in both if g > b]
        worst = f"{len(longer)} ({max(x for _, x in longer):.2f})" if longer else "0"
        print(
            f"| {spec} | {len(solved)}/{len(tasks)} | {_cell(r.times)} | {sum(r.times):.1f} | "
            f"{sum(solved)} | {sum(1 for g, b in pairs if g <= b)}/{len(pairs)} | {worst} |",
            flush=True,
        )
        for f, x in longer:
            print(f"  {spec}: {f.name} {x:.2f}x lama-first's length")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", default="6,10")
    ap.add_argument("--problems", type=int, default=5)
    ap.add_argument("--seed", type=int, default=2026, help="held out: not a tuning seed")
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--methods", default=NSPLAN, help="nsplan methods, separated by ;")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--fdss-max-n", type=int, default=6, help="largest n fdss-1 runs on")
    ap.add_argument("--reference-time", type=float, default=300.0, help="0: no reference run")
    ap.add_argument("--ipc", help="a folder of IPC problems: compare with lama-first on them")
    ap.add_argument(
        "--ipc-glob",
        default="prob*.pddl",
        help="the problem files of --ipc (comma-separated globs)",
    )
    args = ap.parse_args()
    if args.ipc:
        _ipc(args)
        return
    print(
        "| domain | n | method | validated | median time s | median length | "
        "median length / best known | worst | notes |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for dname in args.domains.split(","):
        for n in (int(x) for x in args.ns.split(",")):
            for row in _size(args, dname, n):
                print(row, flush=True)


if __name__ == "__main__":
    main()
