"""``nsplan generate``: write benchmark problems (one domain and size, or the paper sweep)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TextIO

from nsplan.cli.argtypes import bounded_int, seconds
from nsplan.cli.exit_codes import ExitCode, exit_codes_help
from nsplan.domains import DOMAINS, LengthFn, get_domain, paper_domains, write_set, write_sweep
from nsplan.domains.base import MAX_N, MAX_SEED
from nsplan.domains.sweep import MAX_COUNT, PAPER_COUNT
from nsplan.errors import ConfigError

#: Fast Downward configuration used for ``--optimal``: A* with LM-cut, optimal and usable
#: with short time limits (unlike the fdss portfolios, which need 12 s or more).
OPTIMAL_ALIAS = "seq-opt-lmcut"


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``generate`` command."""
    p = subparsers.add_parser(
        "generate",
        help="generate benchmark problems (Blocksworld-new, Gripper-new, Barman-new, IPC forms)",
        description=(
            "Write DIR/domain.pddl and, per problem, DIR/<name>.pddl and DIR/<name>.json "
            "(domain, n, seed, index, scene description, goal instruction, minimal plan "
            "length or null). The same DOMAIN, --n, --seed and index always give the same "
            "bytes. Every problem is solvable by construction."
        ),
        epilog=(
            "examples:\n"
            "  nsplan generate --list\n"
            "  nsplan generate blocksworld-new --n 5 --count 30 --seed 0 --out problems/bw5\n"
            "  nsplan generate gripper-new --n 3 --count 5 --out problems/g3 --optimal\n"
            "  nsplan generate --sweep --out sweep   # the paper's sweep, 30 per domain and n\n"
            "\n" + exit_codes_help()
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", nargs="?", metavar="DOMAIN_NAME", help="a name from --list")
    p.add_argument(
        "--n",
        type=bounded_int(1, MAX_N),
        help=f"problem size (blocks, balls or cocktails; at most {MAX_N})",
    )
    p.add_argument(
        "--count",
        type=bounded_int(1, MAX_COUNT),
        default=None,
        help=f"problems to write (default 1; sweep 30; at most {MAX_COUNT})",
    )
    p.add_argument(
        "--seed", type=bounded_int(0, MAX_SEED), default=0, help="random seed (default 0)"
    )
    p.add_argument("--out", type=Path, help="output folder (created if missing)")
    p.add_argument("--list", action="store_true", help="list the benchmark domains and exit")
    p.add_argument(
        "--sweep",
        action="store_true",
        help="write the paper sweep into OUT/<domain>/n<NN>/ (all paper domains, or DOMAIN_NAME)",
    )
    p.add_argument(
        "--optimal",
        action="store_true",
        help=f"also compute minimal plan lengths with Fast Downward {OPTIMAL_ALIAS} for small n",
    )
    p.add_argument(
        "--optimal-time",
        type=seconds,
        default=10.0,
        metavar="SECONDS",
        help="time limit per problem for --optimal (default 10)",
    )
    p.add_argument(
        "--optimal-max-n",
        type=bounded_int(1, MAX_N),
        default=None,
        metavar="N",
        help="largest n tried by --optimal (default: per domain, see --list)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Generate as asked; return 0, or 2 for unusable options."""
    if args.list:
        return _list(out)
    if args.out is None:
        print("nsplan generate: error: --out is required", file=err)
        return ExitCode.BAD_INPUT
    lengths = _lengths(args) if args.optimal else None
    started = time.perf_counter()
    try:
        if args.sweep:
            return _sweep(args, lengths, started, out)
        return _single(args, lengths, started, out, err)
    except OSError as exc:
        print(f"nsplan generate: error: cannot write to {args.out}: {exc}", file=err)
        return ExitCode.BAD_INPUT


def _list(out: TextIO) -> int:
    for d in DOMAINS.values():
        ns = f"{d.sweep_ns[0]}..{d.sweep_ns[-1]}"
        where = "paper sweep" if d.in_paper_sweep else "IPC form"
        print(
            f"{d.name:16} {where:11} n={ns:6} n>={d.min_n} optimal<={d.optimal_max_n:<2}  "
            f"{d.description}",
            file=out,
        )
    return ExitCode.OK


def _single(
    args: argparse.Namespace, lengths: LengthFn | None, started: float, out: TextIO, err: TextIO
) -> int:
    if args.domain is None:
        print("nsplan generate: error: give DOMAIN_NAME (or --list, or --sweep)", file=err)
        return ExitCode.BAD_INPUT
    if args.n is None:
        print("nsplan generate: error: --n is required", file=err)
        return ExitCode.BAD_INPUT
    domain = get_domain(args.domain)
    count = 1 if args.count is None else args.count
    written = write_set(domain, args.n, count, args.out, args.seed, lengths)
    took = time.perf_counter() - started
    print(
        f"wrote {len(written.names)} {domain.name} problems (n={args.n}, seed={args.seed}) "
        f"to {args.out} in {took:.2f} s",
        file=out,
    )
    return ExitCode.OK


def _sweep(args: argparse.Namespace, lengths: LengthFn | None, started: float, out: TextIO) -> int:
    if args.n is not None:
        raise ConfigError("--sweep writes each domain's paper sizes; drop --n")
    domains = (get_domain(args.domain),) if args.domain else paper_domains()
    count = PAPER_COUNT if args.count is None else args.count
    sets = write_sweep(args.out, count, args.seed, domains, lengths)
    took = time.perf_counter() - started
    for d in domains:
        mine = [s for s in sets if s.domain == d.name]
        total = sum(len(s.names) for s in mine)
        print(f"{d.name}: n={mine[0].n}..{mine[-1].n}, {total} problems", file=out)
    total = sum(len(s.names) for s in sets)
    print(
        f"wrote {total} problems to {args.out} in {took:.2f} s "
        f"(manifest: {args.out / 'manifest.json'})",
        file=out,
    )
    return ExitCode.OK


def _lengths(args: argparse.Namespace) -> LengthFn:
    """Build the optimal-length function; imported here so plain generation needs no planner."""
    from nsplan.domains.optimal import optimal_lengths
    from nsplan.planners import make_planner

    planner = make_planner("fd", alias=OPTIMAL_ALIAS)
    return optimal_lengths(planner, args.optimal_time, args.optimal_max_n)
