"""Entry point: build the parser from the command registry, run, map errors to exit codes."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import TextIO

from nsplan import __version__
from nsplan.cli import generate_cmd, llm_cmd, plan_cmd, solve_cmd, validate_cmd
from nsplan.errors import ContextOverflowError, InputError, LLMConfigError, NsplanError

#: Exit codes shared by every command.
EXIT_OK = 0
EXIT_NEGATIVE = 1  # invalid plan, unsolved problem: a definite "no"
EXIT_BAD_INPUT = 2  # unreadable file, PDDL syntax error, bad option
EXIT_FAILURE = 3  # nsplan or an external tool failed (planner crash, server down)

# Explicit registry: command name -> module with register(subparsers).
COMMANDS: dict[str, Callable[[argparse._SubParsersAction], None]] = {  # type: ignore[type-arg]
    "validate": validate_cmd.register,
    "solve": solve_cmd.register,
    "generate": generate_cmd.register,
    "llm": llm_cmd.register,
    "plan": plan_cmd.register,
}

EPILOG = """\
examples:
  nsplan validate domain.pddl problem.pddl plan.txt
  nsplan validate domain.pddl problem.pddl plan.txt --json
  nsplan validate domain.pddl problem.pddl plan.txt --val /usr/local/bin/Validate

exit codes: 0 success, 1 a definite negative (invalid plan, unsolved), 2 unusable input,
3 a tool nsplan depends on failed (planner crash, model server down).
"""


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per registered command."""
    parser = argparse.ArgumentParser(
        prog="nsplan",
        description="Neuro-symbolic task planning: PDDL, Fast Downward, language models, MCTS.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"nsplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in COMMANDS.values():
        register(sub)
    return parser


def main(
    argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None
) -> int:
    """Run the command line and return its exit code; never raises for bad input."""
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help, --version and usage errors
        code = exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
        return code
    run = getattr(args, "run", None)
    if run is None:
        parser.print_help(out)
        return EXIT_BAD_INPUT
    try:
        return int(run(args, out, err))
    except (InputError, LLMConfigError, ContextOverflowError) as exc:
        print(f"nsplan: error: {exc}", file=err)
        return EXIT_BAD_INPUT
    except NsplanError as exc:
        print(f"nsplan: error: {exc}", file=err)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("nsplan: interrupted", file=err)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`nsplan solve ... | head -1`): not an error.
        # Point stdout at devnull so the interpreter's final flush does not fail again.
        _silence_stdout()
        return EXIT_OK


def _silence_stdout() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
