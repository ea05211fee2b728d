"""``nsplan validate``: judge a plan, optionally also with VAL."""

from __future__ import annotations

import argparse
import json
from typing import Any, TextIO

from nsplan.cli.exit_codes import ExitCode, exit_codes_help
from nsplan.cli.output import print_warnings
from nsplan.model import read_plan, validate
from nsplan.pddl import load_task, read_text


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``validate`` command."""
    p = subparsers.add_parser(
        "validate",
        help="validate a plan against a domain and problem",
        description=(
            "Simulate PLAN from the initial state of PROBLEM. Prints the verdict, or the first "
            "failing step and exactly which preconditions were false, or the unmet goals. "
            "Exit code: 0 valid, 1 invalid, 2 unusable input."
        ),
        epilog=(
            "examples:\n"
            "  nsplan validate domain.pddl p01.pddl p01.plan\n"
            "  nsplan validate domain.pddl p01.pddl p01.plan --json\n"
            "  nsplan validate domain.pddl p01.pddl p01.plan --val   # also run VAL (Validate)\n"
            "\n" + exit_codes_help()
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", help="problem PDDL file")
    p.add_argument("plan", help="IPC plan file: one '(action arg ...)' per line")
    p.add_argument("--json", action="store_true", help="print a machine-readable verdict")
    p.add_argument(
        "--val",
        nargs="?",
        const="",
        default=None,
        metavar="PATH",
        help="also run VAL: PATH, else $VAL, else 'Validate' on PATH; "
        "the plan counts as valid only if both validators accept it",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Validate and print; return 0 if valid, 1 if not.

    VAL output that is not a verdict raises ``ValidatorError`` (exit 3 in ``main``).
    """
    task = load_task(args.domain, args.problem)
    warnings = print_warnings(task, err)
    plan = read_plan(args.plan)
    report = validate(task, plan)
    verdict: dict[str, Any] = {"nsplan": report.to_record(), "warnings": list(warnings)}
    valid = report.valid
    if args.val is not None:
        from nsplan.external.val import find_val, run_val  # the runner only when asked

        binary = find_val(args.val or None)
        val = run_val(binary, read_text(args.domain), read_text(args.problem), read_text(args.plan))
        verdict["val"] = val.to_record()
        verdict["agree"] = val.valid == report.valid
        valid = valid and val.valid
    verdict["valid"] = valid
    if args.json:
        print(json.dumps(verdict, indent=2, sort_keys=True), file=out)
    else:
        print(report.describe(), file=out)
        if args.val is not None:
            v = verdict["val"]
            print(
                f"VAL ({v['binary']}): {'plan valid' if v['valid'] else 'plan invalid'}"
                f" (exit {v['returncode']})",
                file=out,
            )
            if not verdict["agree"]:
                print("warning: nsplan and VAL disagree", file=err)
                print(v["output_tail"], file=err)
    return ExitCode.OK if valid else ExitCode.NEGATIVE
