"""Printing shared by the commands: PDDL warnings and the ``--json`` error object.

Only ``nsplan.cli`` prints (STYLE 6); these helpers keep the wording and the JSON shape the
same in every command.
"""

from __future__ import annotations

import json
from typing import Any, TextIO


def print_warnings(loaded: object, err: TextIO) -> tuple[str, ...]:
    """Print each warning of a loaded task (and of its domain) as ``nsplan: warning: ...``.

    The PDDL reader accepts some inputs leniently (a requirement the domain uses but forgot to
    declare, as VAL and Fast Downward do) and says so in a ``warnings`` tuple; a task without
    that attribute has no warnings. Returns the warnings, in order and without repeats, so a
    ``--json`` result can carry them too.
    """
    seen: dict[str, None] = {}
    for holder in (getattr(loaded, "domain", None), loaded):
        for warning in getattr(holder, "warnings", None) or ():
            seen.setdefault(str(warning), None)
    for warning in seen:
        print(f"nsplan: warning: {warning}", file=err)
    return tuple(seen)


def print_json_error(record: dict[str, Any], exit_code: int, out: TextIO) -> None:
    """Print ``{"error": {..., "exit_code": N}}`` on ``out``: what ``--json`` gives on failure.

    A script reading ``--json`` output then always gets one JSON document on stdout, a result
    or an error, and never has to scrape stderr.
    """
    print(json.dumps({"error": {**record, "exit_code": int(exit_code)}}, sort_keys=True), file=out)


def usage_error_record(message: str) -> dict[str, Any]:
    """Describe a command-line usage error in the shape of ``NsplanError.to_record()``."""
    return {"type": "UsageError", "message": message, "file": None, "line": None, "column": None}
