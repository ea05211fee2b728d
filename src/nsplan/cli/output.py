"""Printing shared by the commands: PDDL warnings, the ``--json`` error object, model progress.

Only ``nsplan.cli`` prints (STYLE 6); these helpers keep the wording and the JSON shape the
same in every command.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from nsplan.errors import ConfigError

if TYPE_CHECKING:
    from nsplan.llm import Progress

#: What a terminal line calls each ledger stage while its model call runs.
STAGE_LABELS = {
    "formulation": "formulating the problem",
    "formulation-scene": "describing the scene",
    "decomposition": "decomposing the goal",
    "mcts-sampling": "sampling plans",
    "cot": "writing a plan",
}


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


def _probe_folder(folder: Path, option: str, path: Path) -> None:
    """Create and remove a hidden file in ``folder``: permission bits do not tell the whole
    story (root ignores them, a read-only mount does not show in them)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".nsplan.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise ConfigError(
            f"{option} {path}: cannot create a file in {folder} ({exc.strerror or exc})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str | Path, option: str) -> None:
    """Raise ``ConfigError`` unless a file can be written at ``path`` (before any work)."""
    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"{option} {path}: is a folder; give a file name")
    folder = target.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise ConfigError(f"{option} {path}: the folder {folder} {what}")
    if target.exists() and not os.access(target, os.W_OK):
        raise ConfigError(f"{option} {path}: the file is not writable")
    _probe_folder(folder, option, target)


def check_output_dir(path: str | Path, option: str) -> None:
    """Raise ``ConfigError`` unless the folder ``path`` exists writable or can be made."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise ConfigError(f"{option} {path}: is a file, not a folder")
    existing = target
    while not existing.exists():  # the nearest ancestor that exists must take a new folder
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{option} {path}: {existing} is not a folder")
    _probe_folder(existing, option, target)


def is_terminal(stream: TextIO) -> bool:
    """Return True when ``stream`` is an interactive terminal (never for files and pipes)."""
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except (OSError, ValueError):  # a closed stream
        return False


class ModelProgress:
    """Draw one terminal line for the model call under way ("... 312 tokens, 41 s").

    Pass the object as a request's progress callback. The callback only stores the latest
    Progress (it runs once per token, inside the model's loop); rich's Live redraws the line
    on its own thread four times a second, so the seconds go on ticking while the model reads
    a long prompt. Draw it only on a terminal (``is_terminal``): logs and ``--json`` output
    get no control codes.
    """

    def __init__(
        self, err: TextIO, *, clock: Callable[[], float] = time.monotonic, refresh_hz: float = 4
    ) -> None:
        self._err = err
        self._clock = clock
        self._refresh_hz = refresh_hz
        self._lock = threading.Lock()
        self._latest: Progress | None = None
        self._label = ""
        self._since = clock()
        self._live: Any = None

    def __call__(self, progress: Progress) -> None:
        """Keep the latest report; the stage's clock restarts when the stage changes."""
        with self._lock:
            if self._latest is None or progress.stage != self._latest.stage:
                self._since = self._clock()
            self._latest = progress

    def line(self) -> str:
        """Return the text of the line as it stands now."""
        with self._lock:
            latest, label, since = self._latest, self._label, self._since
        if latest is not None and latest.stage:
            label = STAGE_LABELS.get(latest.stage, latest.stage)
        seconds = self._clock() - since
        if latest is None:
            return f"nsplan plan: {label} ... {seconds:.0f} s"
        if latest.tokens == 0 and latest.prompt_total:
            done = f"reading prompt {latest.prompt_done}/{latest.prompt_total}"
        else:
            done = f"{latest.tokens} tokens"
            if latest.samples > 1:
                done += f", {latest.samples_done}/{latest.samples} samples"
        return f"nsplan plan: {label} ... {done}, {seconds:.0f} s"

    def start(self, label: str) -> None:
        """Start drawing the line for a phase called ``label`` (until ``stop``)."""
        from rich.console import Console
        from rich.live import Live
        from rich.text import Text

        self.stop()
        with self._lock:
            self._label = label
            self._latest = None
            self._since = self._clock()
        console = Console(file=self._err, highlight=False)
        self._live = Live(
            get_renderable=lambda: Text(self.line(), no_wrap=True, overflow="ellipsis"),
            console=console,
            refresh_per_second=self._refresh_hz,
            transient=False,
            redirect_stdout=False,
            redirect_stderr=False,
        )
        self._live.start()

    def stop(self) -> None:
        """Stop drawing; the last state of the line stays on the terminal."""
        if self._live is not None:
            self._live.stop()
            self._live = None
