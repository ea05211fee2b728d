"""Read PDDL and plan files, naming the file in the error (kept apart from the readers:
importing it costs nothing, so a command that only reads files does not load a parser)."""

from __future__ import annotations

from pathlib import Path

from nsplan.errors import PDDLSemanticError


def read_text(path: str | Path) -> str:
    """Read a PDDL or plan file, naming the file in the error when it cannot be read.

    ``utf-8-sig`` drops a byte-order mark at the start (VAL and Fast Downward read past one).
    """
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except FileNotFoundError as exc:
        raise PDDLSemanticError("file not found", path) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise PDDLSemanticError(f"cannot read file: {exc}", path) from exc
