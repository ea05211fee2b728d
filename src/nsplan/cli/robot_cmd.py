"""``nsplan robot-program`` and ``nsplan simulate``: a plan file as a robot program, or run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TextIO

from nsplan.cli.argtypes import bounded_float, seconds
from nsplan.cli.output import check_output_dir, check_output_file
from nsplan.cli.signals import Interrupted, interruptible
from nsplan.errors import ConfigError
from nsplan.model import read_plan
from nsplan.pddl import load_task

_EXIT_OK, _EXIT_NEGATIVE = 0, 1


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``robot-program`` command."""
    p = subparsers.add_parser(
        "robot-program",
        help="translate a plan into a checked robot program of primitives",
        description=(
            "Translate PLAN (for PROBLEM in DOMAIN) into a straight-line Python program over "
            "robot primitives (pick, place, ...), check it with the ast whitelist and write "
            "it. The plan must validate. Exit code: 0 written, 2 unusable input (including an "
            "invalid plan or an LLM program that fails the check without --fallback)."
        ),
        epilog=(
            "examples:\n"
            "  nsplan robot-program domain.pddl p01.pddl p01.plan -o robot.py\n"
            "  nsplan robot-program domain.pddl p01.pddl p01.plan --translator generic\n"
            "  nsplan robot-program domain.pddl p01.pddl p01.plan --translator llm --fallback"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", help="problem PDDL file")
    p.add_argument("plan", help="IPC plan file")
    p.add_argument("-o", "--output", metavar="ROBOT.py", help="write the program here")
    p.add_argument(
        "--translator",
        choices=("auto", "domain", "generic", "llm"),
        default="auto",
        help="auto (default): the domain's translator if known, else generic",
    )
    p.add_argument("--llm", metavar="SPEC", help="model for --translator llm (default: embedded)")
    p.add_argument(
        "--fallback",
        action="store_true",
        help="with --translator llm: use the deterministic program if the model's fails",
    )
    p.add_argument("--json", action="store_true", help="print the program record as JSON")
    p.set_defaults(run=run_program)


def register_simulate(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``simulate`` command."""
    p = subparsers.add_parser(
        "simulate",
        help="execute a plan on simulated robots (PyBullet) and check the physical goal",
        description=(
            "Run PLANFILE on simulated robots in PyBullet (headless, CPU renderer) and write "
            "scene.png, boxes.json, scene.txt, run.mp4 (or run.gif), key frames and "
            "outcome.json to DIR. Exit code: 0 the goal holds in the simulated world, 1 an "
            "execution failure or unmet goal, 2 unusable input (an invalid plan is refused)."
        ),
        epilog=(
            "examples:\n"
            "  nsplan simulate domain.pddl p01.pddl --plan p01.plan --out sim\n"
            "  nsplan simulate domain.pddl p01.pddl --plan p01.plan --no-video --arms 2"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", help="problem PDDL file")
    p.add_argument("--plan", required=True, metavar="PLANFILE", help="IPC plan file")
    p.add_argument("--out", default="sim", metavar="DIR", help="output directory (default sim)")
    p.add_argument("--no-video", action="store_true", help="do not render a video")
    p.add_argument("--arms", type=int, choices=(1, 2), default=1, help="Blocksworld arms")
    p.add_argument(
        "--fps",
        type=bounded_float(1, 120),
        default=6.0,
        help="video frames per simulated second, 1..120 (default 6)",
    )
    p.add_argument(
        "--step-time-limit", type=seconds, default=60.0, metavar="S", help="wall s per primitive"
    )
    p.add_argument("--json", action="store_true", help="print outcome.json")
    p.set_defaults(run=run_simulate)


def run_program(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Translate, check and write (or print) the robot program."""
    from nsplan.robot import translate

    if args.output:
        check_output_file(args.output, "-o")  # before translating: never lose the program
    task = load_task(args.domain, args.problem)
    plan = read_plan(args.plan)
    model = None
    if args.translator == "llm":
        from nsplan.llm import make_model

        model = make_model(args.llm or "embedded")
    elif args.llm or args.fallback:
        raise ConfigError("--llm and --fallback apply to --translator llm only")
    program = translate(task, plan, translator=args.translator, model=model, fallback=args.fallback)
    if args.output:
        Path(args.output).write_text(program.source, encoding="utf-8")
    if args.json:
        print(json.dumps(program.to_record(), indent=2), file=out)
    elif not args.output:
        print(program.source, end="", file=out)
    else:
        print(
            f"wrote {args.output}: {len(program.calls)} calls, translator {program.translator} "
            f"({program.domain})",
            file=out,
        )
    if program.llm_error:
        print(
            f"note: the model's program failed the check ({program.llm_error}); "
            "the deterministic program was used",
            file=err,
        )
    return _EXIT_OK


def run_simulate(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Simulate and print the verdict; 0 if the goal holds physically, else 1.

    On SIGTERM, SIGHUP or Ctrl-C the run stops, what it wrote is removed (``simulate``
    cleans up on any error), and the exit code is 128 + the signal.
    """
    from nsplan.sim import simulate

    check_output_dir(args.out, "--out")
    task = load_task(args.domain, args.problem)
    plan = read_plan(args.plan)
    try:
        with interruptible():
            outcome = simulate(
                task,
                plan,
                Path(args.out),
                video=not args.no_video,
                arms=args.arms,
                step_time_limit_s=args.step_time_limit,
                fps=args.fps,
            )
    except Interrupted as exc:
        print(f"nsplan: {exc}", file=err)
        return exc.exit_code
    if args.json:
        print(json.dumps(outcome.to_record(), indent=2), file=out)
    else:
        verdict = "goal holds" if outcome.goal_holds else "goal NOT reached"
        print(
            f"simulated {outcome.steps_executed}/{outcome.steps_total} primitives: {verdict}",
            file=out,
        )
        if outcome.failure is not None:
            f = outcome.failure
            print(f"failure at step {f.index + 1} {f.call}: {f.reason}", file=out)
        if outcome.unmet_goals:
            print("unmet goals: " + " ".join(str(g) for g in outcome.unmet_goals), file=out)
        print(
            f"sim time {outcome.sim_time_s:.1f} s, wall {outcome.wall_time_s:.1f} s, "
            f"{outcome.frames} frames; wrote {', '.join(outcome.files)} to {args.out}",
            file=out,
        )
    return _EXIT_OK if outcome.goal_holds else _EXIT_NEGATIVE
