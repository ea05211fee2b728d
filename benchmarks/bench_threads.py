"""Embedded-model generation speed by thread count, with 0, 1 and 2 competing busy processes.

Each measurement runs in a fresh process (so a thread setting or an OpenMP environment
variable applies from the library's load on): it builds ``make_model("embedded?threads=K")``,
loads it and warms it up with a short call, then times one greedy 128-token chat call of a
fixed prompt and prints its tokens/s. Around it the parent keeps N CPU-burning processes
(``python -c "while True: pass"``) running, killed after the measurement.

Variants: ``threads=1``; ``threads=2`` with OpenMP spinning (``OMP_WAIT_POLICY=active``: it
spins longer than an unset variable, which nsplan no longer leaves unset) and with
``passive`` (what nsplan sets); and the default, ``threads=auto``. The xllamacpp wheel is
built with OpenMP, whose barrier spins before it sleeps: the wait policy, not llama.cpp's
``poll``, decides whether a waiting thread burns the core its preempted partner needs. The
load average before each measurement is printed too: on a shared machine other jobs count.

Usage: python benchmarks/bench_threads.py [--repeat 1] [--competitors 0,1,2] [--tokens 128]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

PROMPT = (
    "Write a long, detailed story about a robot arm that stacks coloured blocks on a table, "
    "one block at a time, describing every move."
)
#: (label, spec, environment). nsplan sets OMP_WAIT_POLICY=passive itself unless the
#: environment names a policy, so the spinning variant sets ``active`` explicitly.
VARIANTS: tuple[tuple[str, str, dict[str, str]], ...] = (
    ("threads=1", "embedded?threads=1", {}),
    (
        "threads=2, OMP_WAIT_POLICY=active (spins)",
        "embedded?threads=2",
        {"OMP_WAIT_POLICY": "active"},
    ),
    ("threads=2, OMP_WAIT_POLICY=passive", "embedded?threads=2", {"OMP_WAIT_POLICY": "passive"}),
    ("threads=auto (the default)", "embedded", {}),
)


def _worker(spec: str, tokens: int) -> None:
    """Measure one generation in this process and print it as one JSON line."""
    from nsplan.llm import ChatMessage, Deadline, LLMRequest, make_model

    model = make_model(spec)
    try:
        model.complete(
            LLMRequest(messages=(ChatMessage("user", "Hi"),), temperature=0.0, max_tokens=4)
        )
        request = LLMRequest(
            messages=(ChatMessage("user", PROMPT),),
            temperature=0.0,
            max_tokens=tokens,
            deadline=Deadline.after(300.0),
        )
        start = time.perf_counter()
        completion = model.complete(request)
        wall = time.perf_counter() - start
    finally:
        model.close()
    generated = completion.usage.completion_tokens
    print(json.dumps({"tokens": generated, "seconds": wall, "rate": generated / wall}))


def _burners(count: int) -> list[subprocess.Popen[bytes]]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]


def _measure(spec: str, env: dict[str, str], competitors: int, tokens: int) -> dict[str, float]:
    burners = _burners(competitors)
    try:
        time.sleep(1.0)  # let the burners reach the run queue
        load = os.getloadavg()[0]
        out = subprocess.run(
            [sys.executable, __file__, "--worker", spec, "--tokens", str(tokens)],
            env={**os.environ, **env},
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        ).stdout
    finally:
        for proc in burners:
            proc.kill()
            proc.wait()
    row: dict[str, float] = json.loads(out.strip().splitlines()[-1])
    row["load"] = load
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", metavar="SPEC", help=argparse.SUPPRESS)
    parser.add_argument("--tokens", type=int, default=128)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--competitors", default="0,1,2")
    parser.add_argument("--variants", default="", help="comma-separated variant numbers (1-4)")
    args = parser.parse_args()
    if args.worker:
        _worker(args.worker, args.tokens)
        return
    counts = [int(c) for c in args.competitors.split(",")]
    chosen = [int(v) - 1 for v in args.variants.split(",") if v] or range(len(VARIANTS))
    print(f"cores: {os.cpu_count()}, load before: {os.getloadavg()[0]:.2f}")
    print(f"{args.tokens} greedy tokens, median of {args.repeat}; tokens/s (load average 1 min)")
    print("| variant | " + " | ".join(f"{c} busy" for c in counts) + " |")
    print("| --- |" + " --- |" * len(counts))
    for index in chosen:
        label, spec, env = VARIANTS[index]
        cells = []
        for count in counts:
            rows = [_measure(spec, env, count, args.tokens) for _ in range(args.repeat)]
            rate = statistics.median(r["rate"] for r in rows)
            load = statistics.median(r["load"] for r in rows)
            cells.append(f"{rate:.1f} ({load:.1f})")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
