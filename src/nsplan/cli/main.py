"""Entry point: build the parser from the command registry, run, map errors to exit codes.

Start-up time is part of the interface (a user or a script runs ``nsplan validate`` in a loop),
so a command's module is imported only when that command is asked for: ``nsplan validate``
builds the parser of ``validate`` alone and loads nothing of ``solve``, ``generate`` or ``llm``.
Only ``nsplan``, ``nsplan --help`` and an unknown command build every parser, because argparse
needs them all to list the commands.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any, NoReturn, TextIO

from nsplan import __version__
from nsplan.cli.exit_codes import ExitCode, exit_codes_help
from nsplan.cli.output import print_json_error, usage_error_record
from nsplan.errors import ContextOverflowError, InputError, LLMConfigError, NsplanError

if TYPE_CHECKING:
    from _typeshed import SupportsWrite


def _validate(sub: Any) -> None:
    from nsplan.cli.validate_cmd import register

    register(sub)


def _solve(sub: Any) -> None:
    from nsplan.cli.solve_cmd import register

    register(sub)


def _generate(sub: Any) -> None:
    from nsplan.cli.generate_cmd import register

    register(sub)


def _llm(sub: Any) -> None:
    from nsplan.cli.llm_cmd import register

    register(sub)


def _robot_program(sub: Any) -> None:
    from nsplan.cli.robot_cmd import register

    register(sub)


def _simulate(sub: Any) -> None:
    from nsplan.cli.robot_cmd import register_simulate

    register_simulate(sub)


def _bench(sub: Any) -> None:
    from nsplan.cli.bench_cmd import register

    register(sub)


def _report(sub: Any) -> None:
    from nsplan.cli.bench_cmd import register_report

    register_report(sub)


def _plan(sub: Any) -> None:
    from nsplan.cli.plan_cmd import register

    register(sub)


def _policy(sub: Any) -> None:
    from nsplan.cli.policy_cmd import register

    register(sub)


#: Explicit registry: command name -> the function that adds its subparser. Each imports its
#: command's module when called, that is only when its command runs (see the module
#: docstring); to add a command, add a function and one line here.
COMMANDS: dict[str, Callable[[Any], None]] = {
    "validate": _validate,
    "solve": _solve,
    "generate": _generate,
    "llm": _llm,
    "robot-program": _robot_program,
    "simulate": _simulate,
    "bench": _bench,
    "report": _report,
    "plan": _plan,
    "policy": _policy,
}

EPILOG = (
    "examples:\n"
    "  nsplan validate domain.pddl problem.pddl plan.txt\n"
    "  nsplan validate domain.pddl problem.pddl plan.txt --json\n"
    "  nsplan validate domain.pddl problem.pddl plan.txt --val /usr/local/bin/Validate\n"
    "\n" + exit_codes_help()
)


class _UsageError(Exception):
    """A usage error argparse found, raised instead of its print-and-exit."""

    def __init__(self, parser: argparse.ArgumentParser, message: str) -> None:
        super().__init__(message)
        self.parser = parser
        self.message = message


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors reach ``main``, which prints them to ``err`` (and
    as a JSON error object under ``--json``) instead of argparse writing to sys.stderr."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(self, message)

    def _print_message(self, message: str, file: SupportsWrite[str] | None = None) -> None:
        # argparse swallows OSError here, so `nsplan --help > /dev/full` would exit 0 silently.
        if message:
            (file or sys.stderr).write(message)


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser with a subparser for each of ``commands`` (default: all)."""
    parser = _Parser(
        prog="nsplan",
        description="Neuro-symbolic task planning: PDDL, Fast Downward, language models, MCTS.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"nsplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS if commands is None else commands:
        COMMANDS[name](sub)
    return parser


def _commands_needed(argv: Sequence[str]) -> Iterable[str] | None:
    """Return the commands whose parsers ``argv`` needs; None means all of them.

    The top-level parser takes no option with a value, so the first word that is not an
    option is the command. A help option before it lists every command; ``--version`` alone
    needs no command parser.
    """
    for word in argv:
        if word in ("--", "-h", "--help"):
            break
        if not word.startswith("-"):
            return (word,) if word in COMMANDS else None
    return () if list(argv) == ["--version"] else None


def main(
    argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None
) -> int:
    """Run the command line and return its exit code; never raises for bad input.

    Output that cannot be written (stdout on a full disk, ``> /dev/full``) is one line on
    ``err`` and exit code 3; the output is flushed here, inside the handler, because a
    buffered file would otherwise fail only at interpreter exit, with a traceback.
    """
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        code = _main(argv, out, err)
        out.flush()
        return code
    except KeyboardInterrupt:
        print("nsplan: interrupted", file=err)
        return ExitCode.INTERRUPTED
    except BrokenPipeError:
        # The reader of our output went away (`nsplan solve ... | head -1`): not an error.
        _silence(out)
        return ExitCode.OK
    except OSError as exc:
        _silence(out)
        print(f"nsplan: error: cannot write output: {exc.strerror or exc}", file=err)
        return ExitCode.FAILURE


def _main(argv: list[str], out: TextIO, err: TextIO) -> int:
    """Parse ``argv`` and run its command, mapping nsplan's errors to exit codes."""
    parser = build_parser(_commands_needed(argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits after printing --help or --version
        return exc.code if isinstance(exc.code, int) else ExitCode.BAD_INPUT
    except _UsageError as exc:
        exc.parser.print_usage(err)
        print(f"{exc.parser.prog}: error: {exc.message}", file=err)
        if "--json" in argv:
            print_json_error(usage_error_record(exc.message), ExitCode.BAD_INPUT, out)
        return ExitCode.BAD_INPUT
    run = getattr(args, "run", None)
    if run is None:
        parser.print_help(out)
        return ExitCode.BAD_INPUT
    json_errors = bool(getattr(args, "json", False))
    try:
        return int(run(args, out, err))
    except (InputError, LLMConfigError, ContextOverflowError) as exc:
        return _fail(exc.to_record(), str(exc), ExitCode.BAD_INPUT, json_errors, out, err)
    except NsplanError as exc:
        return _fail(exc.to_record(), str(exc), ExitCode.FAILURE, json_errors, out, err)
    except OSError as exc:
        if exc.filename is None:  # stdout itself failed: main() reports it
            raise
        # A file a command writes (a plan, a record) cannot be written: a failure, not input.
        message = f"{exc.filename}: {exc.strerror or exc}"
        record: dict[str, Any] = {"type": type(exc).__name__, "message": message}
        record |= {"file": str(exc.filename), "line": None, "column": None}
        return _fail(record, message, ExitCode.FAILURE, json_errors, out, err)


def _fail(
    record: dict[str, Any],
    message: str,
    code: ExitCode,
    json_errors: bool,
    out: TextIO,
    err: TextIO,
) -> int:
    """Print the one-line error on ``err`` (and the JSON error object on ``out`` under --json)."""
    print(f"nsplan: error: {message}", file=err)
    if json_errors:
        print_json_error(record, code, out)
    return code


def _silence(out: TextIO) -> None:
    """Silence stdout if ``out`` is it (an in-memory ``out`` in tests needs nothing)."""
    if out is sys.stdout:
        _silence_stdout()


def _silence_stdout() -> None:
    """Point stdout at devnull so the interpreter's final flush does not fail again."""
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass
