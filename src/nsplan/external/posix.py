"""The system calls under the process runner: pre-exec setup, exit waits, group signals.

``nsplan.external.process`` decides *when* a program is started, waited for and killed;
this module holds *how*, one small function per system facility (``prctl`` and
``setrlimit`` between fork and exec, a pidfd wait, ``killpg``, reading the end of an
output file), so the runner reads as its policy.
"""

from __future__ import annotations

import ctypes
import os
import resource
import select
import signal
import sys
import time
from collections.abc import Callable
from typing import IO, Final

__all__ = ["child_setup", "exit_code", "read_tail", "signal_group", "wait_exit"]

_PR_SET_PDEATHSIG: Final = 1


def child_setup(parent_death_signal: bool, memory_mb: int | None) -> Callable[[], None] | None:
    """Return the function the child runs between fork and exec, or None if none is needed.

    Everything it uses is prepared here, in the parent: the child of a threaded process
    should not load libraries or import modules.
    """
    prctl = _load_prctl() if parent_death_signal else None
    if prctl is None and memory_mb is None:
        return None
    parent = os.getpid()
    limit = None if memory_mb is None else memory_mb * (1 << 20)

    def setup() -> None:
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
            if os.getppid() != parent:  # nsplan died before the signal was armed
                os.kill(os.getpid(), signal.SIGKILL)
        if limit is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return setup


def _load_prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        prctl: Callable[..., int] = libc.prctl
    except (OSError, AttributeError):
        return None
    return prctl


def wait_exit(pid: int, timeout_s: float) -> bool:
    """Block until ``pid`` exits or ``timeout_s`` passes; tell whether it (may have) exited."""
    pidfd_open = getattr(os, "pidfd_open", None)
    if pidfd_open is not None:
        try:
            fd = pidfd_open(pid)
        except OSError:
            fd = None
        if fd is not None:
            try:
                ready, _, _ = select.select([fd], [], [], timeout_s)
                return bool(ready)
            finally:
                os.close(fd)
    # No pidfd (not Linux, or an old kernel): poll.
    end = time.monotonic() + timeout_s
    while True:
        if os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None:
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(min(0.005, max(end - time.monotonic(), 0.0)))


def exit_code(info: os.waitid_result) -> int:
    """Return the exit status of ``info``, or minus the signal that ended it (as subprocess)."""
    if info.si_code == os.CLD_EXITED:
        return info.si_status
    return -info.si_status  # killed or dumped by a signal, as subprocess reports it


def signal_group(pgid: int, signum: int) -> None:
    """Send ``signum`` to process group ``pgid``; a group already gone is not an error."""
    try:
        os.killpg(pgid, signum)
    except (ProcessLookupError, PermissionError):
        pass


def read_tail(stream: IO[bytes] | None, limit: int) -> str:
    """Return the last ``limit`` bytes of ``stream`` as text ("" once it is closed)."""
    if stream is None or stream.closed:
        return ""
    size = stream.seek(0, os.SEEK_END)
    stream.seek(max(0, size - limit))
    return stream.read().decode("utf-8", errors="replace")
