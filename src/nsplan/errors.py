"""The exception tree of nsplan.

Library code raises these; only ``nsplan.cli`` turns them into messages and exit codes.
Where a builtin fits, an error also inherits it, so callers may catch either::

    NsplanError
    ├── InputError                      bad input from a user: CLI exit code 2
    │   ├── PDDLError (ValueError)
    │   │   ├── PDDLSyntaxError         file, line, column, what was expected
    │   │   ├── PDDLSemanticError       undeclared name, wrong arity, missing requirement
    │   │   └── UnsupportedPDDLError    valid PDDL that nsplan does not handle
    │   ├── PlanFormatError (ValueError) a plan file that is not IPC plan syntax
    │   ├── RobotProgramError (ValueError) a robot program outside the safe subset; carries line
    │   ├── InvalidPlanError (ValueError) a plan refused for execution: the validator's verdict
    │   └── ConfigError (ValueError)    a bad option value, an unknown planner/domain/backend name
    ├── GroundingError (ValueError)     an action name, arity or object that the task does not have
    ├── InapplicableActionError (ValueError)  apply() on a state where a precondition is false
    ├── PlannerError
    │   ├── PlannerNotFoundError (FileNotFoundError)
    │   └── PlannerCrashError           the planner process failed; carries its stderr tail
    ├── ValidatorError                  an external validator (VAL) could not be run or understood
    └── LLMError
        ├── LLMConfigError (ValueError) bad --llm spec, missing model file, wrong key, unknown model
        ├── LLMConnectionError          server unreachable, timeouts after retries
        ├── LLMResponseError            malformed server reply
        ├── ContextOverflowError        prompt + max tokens exceed the context window (exit 2)
        ├── LogprobsUnavailableError (ValueError)  log-probabilities asked of a model without them
        └── CacheError
            ├── CacheMissError (KeyError)  replay-only mode and the call is not cached
            └── CacheCorruptError       the cache file is not a valid nsplan cache
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


class NsplanError(Exception):
    """Base of every error nsplan raises on purpose."""

    def to_record(self) -> dict[str, Any]:
        """Describe the error as a JSON-able record (what ``--json`` prints for a failure).

        Every key is always present (``None`` when unknown) so that a script can read
        ``file``/``line``/``column`` without first checking the error type.
        """
        return {
            "type": type(self).__name__,
            "message": str(self),
            "file": getattr(self, "source", None),
            "line": getattr(self, "line", None),
            "column": getattr(self, "column", None),
        }


class InputError(NsplanError):
    """The user's input cannot be used."""


class PDDLError(InputError, ValueError):
    """PDDL text that nsplan cannot use; ``source`` names the file or origin."""

    def __init__(self, message: str, source: str | Path | None = None) -> None:
        self.source = str(source) if source is not None else None
        self.message = message
        super().__init__(f"{self.source}: {message}" if self.source else message)


class PDDLSyntaxError(PDDLError):
    """PDDL text that does not parse; carries line, column and what was expected."""

    def __init__(
        self,
        message: str,
        source: str | Path | None = None,
        line: int | None = None,
        column: int | None = None,
        expected: tuple[str, ...] = (),
    ) -> None:
        self.line = line
        self.column = column
        self.expected = expected
        where = f"line {line}, column {column}: " if line is not None else ""
        exp = f" (expected one of: {', '.join(expected)})" if expected else ""
        super().__init__(f"syntax error: {where}{message}{exp}", source)


class PDDLSemanticError(PDDLError):
    """PDDL that parses but names something undeclared, has a wrong arity or lacks a requirement."""


class UnsupportedPDDLError(PDDLError):
    """Valid PDDL using a feature nsplan does not support (named in the message)."""


class PlanFormatError(InputError, ValueError):
    """A plan text that is not in IPC plan syntax; carries the 1-based line number."""

    def __init__(self, message: str, source: str | Path | None = None, line: int | None = None):
        self.source = str(source) if source is not None else None
        self.line = line
        where = f"{self.source}: " if self.source else ""
        at = f"line {line}: " if line is not None else ""
        super().__init__(f"{where}{at}{message}")


class RobotProgramError(InputError, ValueError):
    """A robot program that is not a checked straight-line sequence of whitelisted primitives.

    ``line`` is the 1-based line of the offending statement (None when the fault is not on one
    line, e.g. a program with too few calls); ``message`` says what is wrong there.
    """

    def __init__(self, line: int | None, message: str) -> None:
        self.line = line
        self.message = message
        super().__init__(f"line {line}: {message}" if line is not None else message)


class InvalidPlanError(InputError, ValueError):
    """A plan that does not validate, refused before it is translated or executed."""


class ConfigError(InputError, ValueError):
    """A bad option value or an unknown registry name."""


class GroundingError(NsplanError, ValueError):
    """An action name, arity or object that the task does not have."""


class InapplicableActionError(NsplanError, ValueError):
    """An action applied in a state where some of its preconditions are false."""


class PlannerError(NsplanError):
    """A planner could not be run or failed."""


class PlannerNotFoundError(PlannerError, FileNotFoundError):
    """The planner binary or driver cannot be found; the message says how to install it."""


class PlannerCrashError(PlannerError):
    """The planner process failed; ``stderr_tail`` holds the end of its error output."""

    def __init__(self, message: str, returncode: int | None = None, stderr_tail: str = "") -> None:
        self.returncode = returncode
        self.stderr_tail = stderr_tail
        tail = f"\n--- planner stderr (tail) ---\n{stderr_tail}" if stderr_tail else ""
        super().__init__(f"{message}{tail}")


class ValidatorError(NsplanError):
    """An external validator (VAL) could not be run or its output not understood."""


class LLMError(NsplanError):
    """A language-model call failed."""


class LLMConfigError(LLMError, ValueError):
    """Bad backend spec, missing model file, wrong API key, or unknown model."""


class LLMConnectionError(LLMError):
    """The model server is unreachable or kept timing out."""


class LLMResponseError(LLMError):
    """The model server answered with something that is not a valid reply."""


class ContextOverflowError(LLMError):
    """The prompt plus the requested tokens do not fit the model's context window."""


class CacheError(LLMError):
    """The model-call cache cannot be used."""


class CacheMissError(CacheError, KeyError):
    """Replay-only mode and the call is not in the cache."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else "cache miss"


class CacheCorruptError(CacheError):
    """The cache file exists but is not a valid nsplan cache database."""


class LogprobsUnavailableError(LLMError, ValueError):
    """Token log-probabilities were asked of a sample whose backend gave none."""
