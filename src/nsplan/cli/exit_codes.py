"""The exit codes of every nsplan command, defined once.

Scripts and the sweep harness branch on these, so they are a contract: a definite "no" (an
invalid plan, an unsolved problem) must never look like unusable input, and neither may look
like a tool failing. Fast Downward's driver keeps the same split in its exit codes.
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """What a command's exit status means; ``describe()`` gives the --help text."""

    OK = 0
    NEGATIVE = 1
    BAD_INPUT = 2
    FAILURE = 3
    INTERRUPTED = 130

    def describe(self) -> str:
        """Say in a few words when a command exits with this code."""
        return _MEANING[self]


_MEANING = {
    ExitCode.OK: "success (valid plan, solved, written)",
    ExitCode.NEGATIVE: "a definite negative (invalid plan, unsolved problem)",
    ExitCode.BAD_INPUT: "unusable input (missing or unreadable file, PDDL error, bad option)",
    ExitCode.FAILURE: "a tool nsplan depends on failed (planner crash, model server down, "
    "output not writable)",
    ExitCode.INTERRUPTED: "interrupted (Ctrl-C)",
}


def exit_codes_help() -> str:
    """Return the 'exit codes:' block that every command's --help ends with."""
    lines = [f"  {code.value:<3} {code.describe()}" for code in ExitCode]
    return "exit codes:\n" + "\n".join(lines) + "\n"
