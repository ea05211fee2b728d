"""Measure PDDL loading: time and peak memory of ``load_task`` on small and large problems.

Cases: the 17-block IPC problem (tests/data/ipc/blocksworld/probBLOCKS-17-0.pddl, best of 20
loads) and generated blocksworld problems of about 1, 10 and 50 MB. Each case runs in a fresh
process so that its peak resident memory (``ru_maxrss``) is its own.

    PYTHONPATH=src python benchmarks/bench_load.py [--sizes 1,10,50] [--reader nsplan|library]

``--reader library`` loads through the ``pddl`` library (the reference reader) for comparison.
"""

from __future__ import annotations

import argparse
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "tests" / "data" / "ipc" / "blocksworld" / "domain.pddl"
SMALL = ROOT / "tests" / "data" / "ipc" / "blocksworld" / "probBLOCKS-17-0.pddl"


def generate(path: Path, megabytes: float, seed: int = 0) -> int:
    """Write a random blocksworld problem of about ``megabytes`` MB; return its block count."""
    rng = random.Random(seed)
    n = max(2, int(megabytes * 1e6 / 53))
    names = [f"b{i}" for i in range(n)]
    order = names[:]
    rng.shuffle(order)
    with path.open("w", encoding="utf-8") as out:
        out.write(f"(define (problem big-{n}) (:domain blocks)\n(:objects\n")
        for i in range(0, n, 16):
            out.write(" ".join(names[i : i + 16]) + " - block\n")
        out.write(")\n(:init (handempty)\n")
        below = None
        for i, b in enumerate(order):
            if below is None or rng.random() < 0.3:
                out.write(f" (ontable {b})\n")
            else:
                out.write(f" (on {b} {below})\n")
            nxt = order[i + 1] if i + 1 < n else None
            below = b
            if nxt is None or rng.random() < 0.3:
                out.write(f" (clear {b})\n")
                below = None
        out.write(")\n(:goal (and\n")
        for a, b in zip(names, names[1:], strict=False):
            out.write(f" (on {a} {b})\n")
        out.write(")))\n")
    return n


def one(problem: str, reader: str, repeat: int) -> None:
    """Load one problem ``repeat`` times in this process; print best time and peak memory."""
    if reader == "library":
        sys.path.insert(0, str(ROOT / "tests"))  # the reference reader is test code
        from pddl_reference import load_task_reference as load
    else:
        from nsplan.pddl import load_task as load
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        task = load(DOMAIN, problem)
        best = min(best, time.perf_counter() - start)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{best:.4f} {peak_mb:.0f} {len(task.objects)} {len(task.init)}")


def main() -> None:
    """Run every case in a child process and print a table."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1,10,50", help="generated sizes in MB, comma-separated")
    ap.add_argument("--reader", choices=("nsplan", "library"), default="nsplan")
    ap.add_argument("--one", nargs=2, metavar=("PROBLEM", "REPEAT"), help=argparse.SUPPRESS)
    ap.add_argument("--gen", nargs=2, metavar=("PATH", "MB"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.gen:
        generate(Path(args.gen[0]), float(args.gen[1]))
        return
    if args.one:
        one(args.one[0], args.reader, int(args.one[1]))
        return
    print(f"reader: {args.reader}")
    print(
        f"{'case':>24} {'MB':>6} {'objects':>9} {'facts':>9} {'time s':>8} {'s/MB':>6} "
        f"{'peak MB':>8}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("probBLOCKS-17-0", SMALL, 20)]
        for size in (float(s) for s in args.sizes.split(",") if s):
            path = Path(tmp) / f"gen-{size:g}mb.pddl"
            # In a child: a forked child's ru_maxrss starts at its parent's size.
            subprocess.run([sys.executable, __file__, "--gen", str(path), str(size)], check=True)
            cases.append((f"generated {size:g} MB", path, 1))
        for label, path, repeat in cases:
            mb = path.stat().st_size / 1e6
            proc = subprocess.run(
                [sys.executable, __file__, "--reader", args.reader]
                + ["--one", str(path), str(repeat)],
                capture_output=True,
                text=True,
                check=True,
            )
            secs, peak, objs, facts = proc.stdout.split()
            print(
                f"{label:>24} {mb:6.2f} {objs:>9} {facts:>9} {float(secs):8.4f} "
                f"{float(secs) / mb:6.2f} {peak:>8}"
            )


if __name__ == "__main__":
    main()
