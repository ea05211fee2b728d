"""``nsplan solve``: run one planner on a PDDL domain and problem."""

from __future__ import annotations

import argparse
import json
from typing import Any, TextIO

from nsplan.cli.exit_codes import ExitCode
from nsplan.cli.output import check_output_file, print_warnings
from nsplan.cli.signals import until_signal
from nsplan.errors import ConfigError
from nsplan.model import Task, format_plan, write_plan
from nsplan.pddl import load_task
from nsplan.planners import FD_CONFIGS, PLANNERS, Budget, PlanResult, Status, make_planner

DEFAULT_TIME_LIMIT_S = 60.0


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``solve`` command."""
    p = subparsers.add_parser(
        "solve",
        help="find a plan with Fast Downward or a reference search",
        description=(
            "Solve PROBLEM in DOMAIN. Prints status, plan length, cost and time, and writes "
            "the plan as an IPC plan file with -o (otherwise prints it). Exit code: 0 solved, "
            "1 proven unsolvable or unsolved (incomplete search, time or memory limit), "
            "2 unusable input (including a --search string Fast Downward rejects), "
            "3 the planner failed."
        ),
        epilog=(
            "examples:\n"
            "  nsplan solve domain.pddl p01.pddl -o p01.plan\n"
            "  nsplan solve domain.pddl p01.pddl --alias seq-opt-fdss-1 --time-limit 60\n"
            "  nsplan solve domain.pddl p01.pddl --search 'astar(lmcut())' --json\n"
            "  nsplan solve domain.pddl p01.pddl --planner bfs\n"
            f"\nFast Downward aliases: {', '.join(sorted(FD_CONFIGS))}"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", help="problem PDDL file")
    p.add_argument(
        "--planner", choices=sorted(PLANNERS), default="fd", help="planner (default: fd)"
    )
    p.add_argument("--alias", metavar="NAME", help="Fast Downward configuration (lama-first)")
    p.add_argument("--search", metavar="STRING", help="free-form Fast Downward --search option")
    p.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_TIME_LIMIT_S,
        metavar="SECONDS",
        help=f"wall-clock limit (default {DEFAULT_TIME_LIMIT_S:g})",
    )
    p.add_argument("--memory-limit", type=int, metavar="MB", help="planner memory limit in MiB")
    p.add_argument("-o", "--output", metavar="PLANFILE", help="write the plan to PLANFILE")
    p.add_argument("--json", action="store_true", help="print a machine-readable result")
    p.add_argument(
        "--fast-downward",
        metavar="PATH",
        help="fast-downward.py (or its directory); default $FAST_DOWNWARD, else the "
        "installed up-fast-downward package",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Solve, print, write the plan; return 0 solved, 1 unsolved, 2 bad input (also a
    planner rejecting its input), 3 planner failure or a plan file that cannot be written.

    SIGTERM and SIGHUP stop the command as Ctrl-C does (the planner's process group is
    killed and its temporary folder removed); the exit code is then 128 + the signal.
    """
    return until_signal(lambda: _solve(args, out, err), err)


def _solve(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    options = _planner_options(args)
    budget = Budget(time_s=args.time_limit, memory_mb=args.memory_limit)
    if args.output:
        check_output_file(args.output, "-o")  # before planning: never lose a plan to a bad path
    task = load_task(args.domain, args.problem)
    print_warnings(task, err)
    planner = make_planner(args.planner, **options)
    result = planner.solve(task, budget)
    write_error: OSError | None = None
    if result.plan is not None and args.output:
        try:
            write_plan(args.output, result.plan, _plan_cost(result, task))
        except OSError as exc:
            # The path was fine before planning (now a full disk, a folder removed
            # meanwhile): the plan is printed below so that it is not lost, then we fail.
            write_error = exc
    if args.json:
        record = result.to_record()
        record["plan_file"] = args.output if write_error is None else None
        print(json.dumps(record, indent=2, sort_keys=True), file=out)
    else:
        _print_summary(result, out)
        if result.plan is not None and (not args.output or write_error is not None):
            print(format_plan(result.plan, _plan_cost(result, task)), end="", file=out)
    if write_error is not None:
        print(f"nsplan: error: cannot write the plan to {args.output}: {write_error}", file=err)
        return ExitCode.FAILURE
    return _exit_code(result, err)


def _exit_code(result: PlanResult, err: TextIO) -> int:
    """Map a result onto the exit code; explain errors and rejections on ``err``.

    A planner rejecting its input (``UNSUPPORTED``: the PDDL, a --search string, a task the
    search cannot take) is the user's to fix, so it is bad input, not a planner failure.
    """
    if result.status in (Status.ERROR, Status.UNSUPPORTED):
        print(f"nsplan: error: {result.message}", file=err)
        if result.stderr_tail:
            print(f"--- planner stderr (tail) ---\n{result.stderr_tail}", file=err)
        return ExitCode.BAD_INPUT if result.status is Status.UNSUPPORTED else ExitCode.FAILURE
    return ExitCode.OK if result.solved else ExitCode.NEGATIVE


def _planner_options(args: argparse.Namespace) -> dict[str, Any]:
    if args.planner != "fd":
        for flag, value in (
            ("--alias", args.alias),
            ("--search", args.search),
            ("--fast-downward", args.fast_downward),
        ):
            if value is not None:
                raise ConfigError(f"{flag} applies to --planner fd only")
        return {}
    return {"alias": args.alias, "search": args.search, "driver": args.fast_downward}


def _plan_cost(result: PlanResult, task: Task) -> int | None:
    """Return the cost for the plan file's comment; None marks a unit-cost task."""
    if result.cost is None or ":action-costs" not in task.requirements:
        return None
    return int(result.cost)


def _print_summary(result: PlanResult, out: TextIO) -> None:
    length = len(result.plan) if result.plan is not None else "-"
    cost = f"{result.cost:g}" if result.cost is not None else "-"
    print(f"status: {result.status.value}", file=out)
    print(f"planner: {result.planner} ({result.config})", file=out)
    print(f"length: {length}", file=out)
    print(f"cost: {cost}", file=out)
    planner_time = ""
    if result.planner_time_s is not None and result.planner_time_s != result.wall_time_s:
        planner_time = f" (planner reports {result.planner_time_s:.2f} s)"
    print(f"time: {result.wall_time_s:.3f} s{planner_time}", file=out)
    if result.message:
        print(f"note: {result.message}", file=out)
