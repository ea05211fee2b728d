"""Speed of the embedded model (SmolLM2-135M-Instruct, Q4_1, llama.cpp in-process) and the cache.

Prints:
- model load time, and the time to a first 32-token chat sample with and without the load;
- prompt processing in tokens/s (distinct ~500-token prompts, 1 generated token, so the
  prompt cache cannot help);
- generation in tokens/s (short prompt, 128 tokens, temperature 0.8; the whole call is timed,
  the short prompt included);
- n=4 samples with 1 and with 4 parallel slots (the second is faster but not bit-reproducible);
- the cost of a cache hit (in-process, per call) and of a whole second `nsplan llm complete`
  run answered from the cache (a fresh process: interpreter start, imports, lookup).

The load average is printed before and after: on a shared 2-core machine, other processes
slow llama.cpp's 2 threads dramatically, so read the figures with it.

Usage: python benchmarks/bench_llm.py [--repeat 3] [--threads 2] [--no-parallel]
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nsplan.llm import CachedModel, ChatMessage, LLMCache, LLMRequest
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model

WORDS = "block table gripper hand stack unstack pick put room ball door key robot shelf cup".split()


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (1 min), {five:.2f} (5 min)"


def _prompt(rng: random.Random, words: int) -> str:
    return " ".join(rng.choice(WORDS) for _ in range(words))


def _model(threads: int, parallel: int = 1) -> EmbeddedModel:
    return EmbeddedModel(
        EmbeddedConfig(
            find_embedded_model(), n_threads=threads, parallel=parallel, backend="embedded"
        )
    )


def _row(label: str, value: str) -> None:
    print(f"{label + ':':<44} {value}")


def _rate(tokens: int, seconds: float) -> str:
    return f"{tokens / seconds:8.1f} tokens/s"


def _first_samples(threads: int) -> EmbeddedModel:
    """Time a first sample with the load (a fresh model object) and one without; keep the model."""
    start = time.perf_counter()
    model = _model(threads)
    colours = LLMRequest(messages=(ChatMessage("user", "Name three colours."),), max_tokens=32)
    first = model.complete(colours)
    with_load = time.perf_counter() - start
    start = time.perf_counter()
    animals = LLMRequest(messages=(ChatMessage("user", "Name three animals."),), max_tokens=32)
    second = model.complete(animals)
    without_load = time.perf_counter() - start
    _row("model load", f"{model.load_time_s or 0.0:8.3f} s")
    _row(
        "first sample, including load",
        f"{with_load:8.3f} s ({first.usage.completion_tokens} tokens)",
    )
    _row(
        "first sample, model loaded",
        f"{without_load:8.3f} s ({second.usage.completion_tokens} tokens)",
    )
    return model


def _prompt_processing(model: EmbeddedModel, rng: random.Random, repeat: int) -> None:
    """Time distinct long prompts with one generated token, so the prompt cache cannot help."""
    rates, sizes = [], []
    for _ in range(repeat):
        done = model.complete(LLMRequest(prompt=_prompt(rng, 450), max_tokens=1, temperature=0.0))
        rates.append(done.usage.prompt_tokens / done.usage.wall_time_s)
        sizes.append(done.usage.prompt_tokens)
    _row(
        f"prompt processing (~{sizes[0]} tokens)",
        f"{statistics.median(rates):8.1f} tokens/s (median of {repeat})",
    )


def _generation(model: EmbeddedModel, rng: random.Random, repeat: int) -> None:
    """Time 128-token generations from short distinct prompts."""
    rates, sizes = [], []
    for i in range(repeat):
        request = LLMRequest(
            prompt=f"Story {i}: {_prompt(rng, 6)}.", max_tokens=128, temperature=0.8
        )
        done = model.complete(request)
        rates.append(done.usage.completion_tokens / done.usage.wall_time_s)
        sizes.append(done.usage.completion_tokens)
    _row(
        f"generation ({min(sizes)}-{max(sizes)} tokens)",
        f"{statistics.median(rates):8.1f} tokens/s (median of {repeat})",
    )


def _n_samples(model: EmbeddedModel, rng: random.Random, threads: int, parallel: bool) -> None:
    """Time n=4 samples on 1 slot (then close ``model``), and on 4 slots if ``parallel``."""
    request = LLMRequest(prompt="Plan: " + _prompt(rng, 8), n=4, max_tokens=64, temperature=0.8)
    done = model.complete(request)
    _row(
        "n=4 x 64 tokens, 1 slot", f"{_rate(done.usage.completion_tokens, done.usage.wall_time_s)}"
    )
    model.close()
    if parallel:
        slots = _model(threads, parallel=4)
        slots.complete(LLMRequest(prompt="warm up", max_tokens=2))
        done = slots.complete(request)
        _row(
            "n=4 x 64 tokens, 4 slots", _rate(done.usage.completion_tokens, done.usage.wall_time_s)
        )
        slots.close()


def _cache_hit(threads: int, cache_file: Path) -> None:
    """Time an in-process cache hit, leaving the stored answer in ``cache_file``."""
    cached = CachedModel(_model(threads), LLMCache(cache_file))
    hit_request = LLMRequest(prompt="Once upon a time", max_tokens=128, temperature=0.8)
    stored = cached.complete(hit_request)
    hits = 2000
    start = time.perf_counter()
    for _ in range(hits):
        cached.complete(hit_request)
    per_hit = (time.perf_counter() - start) / hits
    tokens = len(stored.samples[0].tokens)
    _row(f"cache hit (1 sample, {tokens} tokens)", f"{per_hit * 1e6:8.1f} us per call")
    cached.close()


def _cli_rerun(cache_file: Path) -> None:
    """Time `nsplan llm complete` twice in fresh processes: generated, then from the cache."""
    env = dict(os.environ, NSPLAN_CACHE=str(cache_file))
    argv = [
        sys.executable,
        "-m",
        "nsplan",
        "llm",
        "complete",
        "Say hello.",
        "--max-tokens",
        "32",
    ]
    times = []
    for _ in range(2):
        start = time.perf_counter()
        subprocess.run(argv, env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    _row("`nsplan llm complete`, first run", f"{times[0]:8.3f} s (start, load, generate)")
    _row("`nsplan llm complete`, cached rerun", f"{times[1]:8.3f} s (start, lookup)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--no-parallel", action="store_true", help="skip the parallel-slot run")
    args = parser.parse_args()
    rng = random.Random(0)  # one stream, drawn in this order, so every run sends the same prompts
    _row("machine", f"{os.cpu_count()} CPUs; load average {_load()}")
    _row("model", f"{find_embedded_model().name}, threads={args.threads}")
    model = _first_samples(args.threads)
    _prompt_processing(model, rng, args.repeat)
    _generation(model, rng, args.repeat)
    _n_samples(model, rng, args.threads, parallel=not args.no_parallel)
    with tempfile.TemporaryDirectory() as tmp:
        cache_file = Path(tmp) / "bench.sqlite3"
        _cache_hit(args.threads, cache_file)
        _cli_rerun(cache_file)
    _row("load average after", _load())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
