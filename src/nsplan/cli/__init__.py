"""The command line: argument parsing, printing and exit codes.

This package is the only place in nsplan that prints or exits. Each command group lives in
its own module exposing ``register(subparsers)``; ``nsplan.cli.main.COMMANDS`` lists them
explicitly and imports a command's module only when that command runs.
"""

from nsplan.cli.main import main

__all__ = ["main"]
