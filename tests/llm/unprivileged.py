"""Run a function where file permissions hold: in a forked child, as ``nobody`` when root.

Root ignores file modes, so a test of "this file is read-only" run as root would prove
nothing. The child is forked (not a fresh interpreter) because the interpreter lives under
/root, which ``nobody`` cannot read; it reports back through a pipe as JSON.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

NOBODY = 65534


def run_unprivileged(fn: Callable[[], Any]) -> dict[str, Any]:
    """Return ``{"value": fn()}`` or ``{"error": type name, "message": text}`` from a child."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: drop root, run, report, leave without running pytest's exit code
        os.close(read_end)
        try:
            if os.geteuid() == 0:
                os.setgroups([])
                os.setgid(NOBODY)
                os.setuid(NOBODY)
            result: dict[str, Any] = {"value": fn()}
        except BaseException as exc:  # everything is reported to the parent
            result = {"error": type(exc).__name__, "message": str(exc)}
        with os.fdopen(write_end, "w") as fh:
            json.dump(result, fh, default=str)
        os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end) as fh:
        data = fh.read()
    os.waitpid(pid, 0)
    return json.loads(data) if data else {"error": "NoReport", "message": "the child died"}


@contextmanager
def shared_folder() -> Iterator[Path]:
    """Yield a fresh folder that ``nobody`` can reach (pytest's tmp_path is root-only)."""
    root = Path(tempfile.mkdtemp(prefix="nsplan-ro-", dir="/tmp"))
    root.chmod(0o777)
    try:
        yield root
    finally:
        for path in [root, *root.rglob("*")]:
            if path.is_dir():
                path.chmod(stat.S_IRWXU)
        shutil.rmtree(root, ignore_errors=True)
