"""Turn SIGTERM and SIGHUP into an exception, as Python already does for SIGINT.

Python's default for SIGTERM and SIGHUP is to die on the spot: no ``finally`` runs, so a
planner started by nsplan would be left running and its temporary folder left behind (the
process runner's guardian would still kill it, but not tidily). Inside ``interruptible()``
the three signals raise ``Interrupted``, so the runner's clean-up (kill the process group,
remove the scratch directory) runs while the exception unwinds, and the command exits with
``128 + signal`` as a shell expects.

The handlers are installed by the command line only, for the duration of one command, and
restored afterwards: library code installs none (no global state). Only the first signal
raises; later ones (a second Ctrl-C while cleaning up) are ignored until the block ends, so
the clean-up itself cannot be cut short.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import TextIO

__all__ = ["Interrupted", "interruptible", "until_signal"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """A termination signal arrived; ``exit_code`` is the shell's ``128 + signal``."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")

    @property
    def exit_code(self) -> int:
        """Return the exit code a shell reports for a process ended by this signal."""
        return 128 + self.signum


@contextmanager
def interruptible() -> Iterator[None]:
    """Raise ``Interrupted`` on SIGINT, SIGTERM or SIGHUP inside the block (once).

    Signal handlers can only be set from the main thread; elsewhere (a test calling
    ``main()`` from a worker thread) the block runs with the handlers as they are.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        if fired:
            return
        fired.append(signum)
        raise Interrupted(signum)

    previous = {signum: signal.signal(signum, handler) for signum in _SIGNALS}
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


def until_signal(run: Callable[[], int], err: TextIO, note: str = "") -> int:
    """Return ``run()``, or, when a signal stops it, say so in one line on ``err`` (with
    ``note`` after it) and return ``128 + signal``: the one way a command ends on a signal."""
    try:
        with interruptible():
            return run()
    except Interrupted as exc:
        print(f"nsplan: {exc}{note}", file=err)
        return exc.exit_code
