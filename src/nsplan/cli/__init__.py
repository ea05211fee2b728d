"""The command line: argument parsing, printing and exit codes.

This package is the only place in nsplan that prints or exits. Each command group lives in
its own module exposing ``register(subparsers)``; the registry below lists them explicitly.
"""

from nsplan.cli.main import main

__all__ = ["main"]
