"""``nsplan policy``: make training data, train the LoRA policy, export it for llama.cpp."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from nsplan.cli.argtypes import bounded_int, positive_float
from nsplan.cli.exit_codes import ExitCode
from nsplan.cli.output import check_output_file
from nsplan.errors import ConfigError
from nsplan.policy.heldout import (
    SHIPPED_PROBLEMS,
    SHIPPED_SECONDARY,
    SHIPPED_SEED,
    SHIPPED_SIZES,
)

#: Problems per size for the plan task, per domain, of the shipped adapter's training set.
DEFAULT_PROBLEMS = dict(SHIPPED_PROBLEMS)
#: The sub-problems of v2's examples by default (the shortest sub-plans, docs/policy.md).
V2_SUBGOALS = "landmarks"


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``policy`` command and its ``data``, ``train`` and ``export`` subcommands."""
    p = subparsers.add_parser(
        "policy",
        help="train the embedded model's LoRA planning policy (data, train, export)",
        description=(
            "Make training examples from the generators, fine-tune the embedded SmolLM2 with "
            "LoRA on the CPU, and write the adapter as a GGUF LoRA file for llama.cpp. "
            "`train` makes the examples itself when --examples is not given. Problems and "
            "sub-problems of the evaluation set (seed 0, compared by content hash) are left "
            "out, and the summary says how many."
        ),
        epilog=(
            "examples:\n"
            "  nsplan policy data --out examples.jsonl --jobs 2\n"
            "  nsplan policy data --out v2.jsonl --prompt plan_policy_v2  # landmarks, suffixes\n"
            "  nsplan policy train --out runs/policy --hours 1 --threads 2\n"
            "  nsplan policy export runs/policy"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="policy_command", required=True, metavar="COMMAND")
    data = sub.add_parser("data", help="write training examples as JSON lines")
    data.add_argument("--out", required=True, type=Path, metavar="FILE.jsonl")
    _data_options(data)
    data.set_defaults(run=run_data)
    train = sub.add_parser("train", help="train (or resume) the adapter and export it")
    train.add_argument("--out", required=True, type=Path, metavar="DIR", help="run folder")
    train.add_argument("--examples", type=Path, metavar="FILE.jsonl", help="existing examples")
    _data_options(train)
    budget = train.add_mutually_exclusive_group()
    budget.add_argument(
        "--hours", type=positive_float(1000), help="budget in hours at the reference rate"
    )
    budget.add_argument("--tokens", type=int, help="budget in trained tokens")
    train.add_argument("--rank", type=int, default=16)
    train.add_argument("--alpha", type=int, default=32)
    train.add_argument("--lr", type=positive_float(1.0), default=3e-4, help="in (0, 1]")
    train.add_argument("--train-seed", type=int, default=0, help="seed of order and init")
    train.add_argument("--threads", type=int, default=2, help="CPU threads for torch")
    train.set_defaults(run=run_train)
    export = sub.add_parser("export", help="write DIR/adapter.gguf from DIR's checkpoint")
    export.add_argument("out", type=Path, metavar="DIR")
    export.add_argument(
        "--examples",
        type=Path,
        metavar="FILE.jsonl",
        help="the run's examples file: record its hash and what it trains on in DIR",
    )
    export.set_defaults(run=run_export)


def _data_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--domains",
        default=",".join(DEFAULT_PROBLEMS),
        help="comma-separated benchmark domains (default: the three -new domains)",
    )
    p.add_argument(
        "--problems",
        help="problems per size: K for every domain, or DOMAIN=K,... (default: "
        + ",".join(f"{d}={k}" for d, k in DEFAULT_PROBLEMS.items())
        + ")",
    )
    p.add_argument(
        "--sizes",
        default=f"{SHIPPED_SIZES[0]}-{SHIPPED_SIZES[-1]}",
        help="sizes n: LO-HI, LO..HI or a comma list",
    )
    p.add_argument(
        "--secondary",
        type=bounded_int(0, 10_000),
        default=SHIPPED_SECONDARY,
        help="problems per size for subgoals and formulation examples",
    )
    p.add_argument("--seed", type=int, default=SHIPPED_SEED, help="first training seed (>= 1000)")
    p.add_argument("--jobs", type=bounded_int(1, 256), default=1, help="processes making examples")
    p.add_argument(
        "--prompt",
        choices=("plan_policy_v1", "plan_policy_v2"),
        default="plan_policy_v1",
        help="the plan prompt of the examples (and the adapter's manifest); default v1",
    )
    p.add_argument(
        "--subgoals",
        choices=("agenda", "landmarks", "literal"),
        help=f"the decomposer that makes the sub-problems (default: agenda for v1, "
        f"{V2_SUBGOALS} for v2)",
    )
    p.add_argument(
        "--suffixes",
        action=argparse.BooleanOptionalAction,
        help="also every state along each target sub-plan (default: on for v2, off for v1)",
    )


def _plan_data(args: argparse.Namespace) -> Any:
    """Resolve --prompt, --subgoals and --suffixes into the plan examples' recipe."""
    from nsplan.policy.plan_data import PlanData

    v2 = args.prompt != "plan_policy_v1"
    subgoals = args.subgoals or (V2_SUBGOALS if v2 else "agenda")
    return PlanData(args.prompt, subgoals, v2 if args.suffixes is None else args.suffixes)


def _problems(args: argparse.Namespace) -> dict[str, int]:
    domains = [d.strip() for d in args.domains.split(",") if d.strip()]
    if not domains:
        raise ConfigError("--domains names no domain")
    spec = args.problems
    if spec is None:
        return {d: DEFAULT_PROBLEMS.get(d, 25) for d in domains}
    if "=" not in spec:
        return {d: _count(spec) for d in domains}
    given = dict(part.split("=", 1) for part in spec.split(",") if part)
    unknown = sorted(set(given) - set(domains))
    if unknown:
        raise ConfigError(f"--problems names domains not in --domains: {', '.join(unknown)}")
    return {d: _count(given.get(d, "0")) for d in domains}


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ConfigError(f"a problem count must be an integer, not {text!r}") from None
    if not 0 <= value <= 10_000:
        raise ConfigError(f"a problem count must be between 0 and 10000, not {value}")
    return value


def _write_data(args: argparse.Namespace, path: Path, err: TextIO) -> dict[str, Any]:
    from nsplan.bench.config import parse_n_range
    from nsplan.policy.data import (
        Skipped,
        TrainingExample,
        generate_problem_examples,
        training_items,
        write_examples,
    )
    from nsplan.policy.heldout import EVAL_COUNT, EVAL_DOMAINS, evaluation_heldout

    sizes = parse_n_range(args.sizes, "--sizes")
    problems = _problems(args)
    items = training_items(problems, sizes, args.secondary, seed=args.seed)
    plan_data = _plan_data(args)
    sub_domains = [d for d in problems if d in EVAL_DOMAINS]
    print(
        f"holding out the evaluation problems and the sub-problems of "
        f"{EVAL_COUNT} x {len(sub_domains)} domain(s) x {len(sizes)} size(s) ...",
        file=err,
    )
    heldout = evaluation_heldout(sizes, sub_domains, jobs=args.jobs)
    print(f"making examples of {len(items)} problems with {args.jobs} job(s) ...", file=err)
    skipped = Skipped()

    def examples() -> Iterator[TrainingExample]:
        nonlocal skipped
        for made in generate_problem_examples(items, heldout, args.jobs, plan_data):
            skipped += made.skipped
            yield from made.examples

    count, digest = write_examples(path, examples())
    print(f"{count} examples -> {path} (sha256 {digest[:12]})", file=err)
    print(
        f"held out: {skipped.problems} training problem(s) that are evaluation problems "
        f"or sub-problems, {skipped.subproblems} sub-problem(s) of other training problems",
        file=err,
    )
    return {
        "examples": count,
        "sha256": digest,
        "problems": len(items),
        "plan_data": plan_data.to_record(),
        "skipped": skipped.to_record(),
        "heldout": {
            "problems": len(heldout.problems),
            "subproblems": len(heldout.subproblems),
            "sub_sizes": list(heldout.sub_sizes),
        },
    }


def run_data(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Write the training examples."""
    if not args.out.parent.is_dir():
        raise ConfigError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    if args.out.is_dir():
        raise ConfigError(f"--out {args.out} is a folder; name the .jsonl file to write")
    check_output_file(args.out, "--out")  # an unwritable file is bad input, found now
    record = _write_data(args, args.out, err)
    print(json.dumps(record, sort_keys=True), file=out)
    return ExitCode.OK


def run_train(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Make the examples if needed, train or resume, and export the adapter."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from nsplan.policy.adapter import write_adapter
    from nsplan.policy.train import TOKENS_PER_HOUR, TrainConfig, train

    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} is a file, not a folder")
    if args.examples is not None and not args.examples.is_file():
        raise ConfigError(f"--examples {args.examples}: no such file")
    examples = args.examples if args.examples is not None else args.out / "examples.jsonl"
    tokens = args.tokens if args.tokens is not None else int((args.hours or 1.0) * TOKENS_PER_HOUR)
    cfg = TrainConfig(  # checked before any work
        examples=examples,
        out=args.out,
        tokens=tokens,
        rank=args.rank,
        alpha=args.alpha,
        lr=args.lr,
        seed=args.train_seed,
        threads=args.threads,
        prompt=args.prompt,
    )
    if args.examples is None and not examples.exists():
        args.out.mkdir(parents=True, exist_ok=True)
        _write_data(args, examples, err)
    _check_prompt(examples, args.prompt)
    # Otherwise the folder appears with the first checkpoint: bad examples leave nothing.
    with Progress(
        TextColumn("training"),
        BarColumn(),
        TextColumn("{task.completed:,.0f}/{task.total:,.0f} tokens"),
        TextColumn("loss {task.fields[loss]:.3f}  {task.fields[rate]:.0f} tok/s"),
        TimeRemainingColumn(),
        console=_console(err),
    ) as bar:
        job = bar.add_task("train", total=tokens, loss=float("nan"), rate=0.0)

        plain = not getattr(err, "isatty", lambda: False)()
        last = [0.0]

        def progress(done: int, total: int, loss: float, rate: float) -> None:
            bar.update(job, completed=done, loss=loss, rate=rate)
            now = time.monotonic()
            if plain and now - last[0] >= 60:  # a log file gets one line a minute
                last[0] = now
                print(f"{done}/{total} tokens, loss {loss:.3f}, {rate:.0f} tok/s", file=err)
                err.flush()

        result = train(cfg, progress=progress)
    manifest = write_adapter(
        args.out,
        cfg.to_record(),
        examples,
        result={
            "tokens": result.tokens,
            "steps": result.steps,
            "loss": round(result.loss, 4),
            "wall_time_s": round(result.wall_time_s, 1),
            "resumed_from_step": result.resumed_from_step,
            "command": "nsplan " + shlex.join(sys.argv[1:]) if sys.argv else "",
        },
    )
    print(json.dumps(manifest, indent=1, sort_keys=True), file=out)
    return ExitCode.OK


def _check_prompt(path: Path, prompt: str) -> None:
    """Refuse examples whose plan prompts are not ``prompt``: the manifest would lie."""
    from nsplan.policy.example_file import read_examples
    from nsplan.policy.plan_data import prompt_matches

    for ex in read_examples(path):
        if ex.task == "plan" and not prompt_matches(prompt, ex.messages[-1].content):
            raise ConfigError(
                f"{path}: example {ex.key} is not written in --prompt {prompt}; "
                "make the examples with the same --prompt"
            )


def run_export(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Export DIR's checkpoint to DIR/adapter.gguf."""
    from nsplan.policy.adapter import write_adapter

    state = args.out / "checkpoint" / "state.json"
    if not state.exists():
        raise ConfigError(f"{args.out} holds no checkpoint ({state} is missing)")
    if args.examples is not None and not args.examples.is_file():
        raise ConfigError(f"--examples {args.examples}: no such file")
    record = json.loads(state.read_text())
    manifest = write_adapter(
        args.out,
        record["config"],
        args.examples,
        result={
            "tokens": record["tokens"],
            "steps": record["step"],
            "loss": round(record["loss"], 4),
        },
        reexport=True,
    )
    print(json.dumps(manifest, indent=1, sort_keys=True), file=out)
    return ExitCode.OK


def _console(err: TextIO) -> Any:
    from rich.console import Console

    return Console(file=err)
