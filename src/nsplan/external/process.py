"""Run an external program so that neither it nor its children nor its files outlive the call.

Every external tool nsplan starts (Fast Downward, VAL, later the simulator and model servers)
goes through here, so the guarantees are written once:

- **Own session.** The program runs in a new session and process group, so a terminal's
  Ctrl-C reaches nsplan only, and nsplan can stop the program together with every process
  it started (Fast Downward's driver runs the translator and the search as children).
- **Clean-up on every exit path.** When the call ends (normally, at the deadline, or by an
  exception such as ``KeyboardInterrupt`` or the CLI's SIGTERM/SIGHUP handler) the whole
  group gets SIGKILL, also after a normal exit, before the program is reaped (so its process
  group id cannot have been reused by then).
- **Dies with nsplan, even on SIGKILL.** A *guardian* (``/bin/sh``, in a session of its
  own, started before the program) blocks on the read end of a pipe whose write end only
  nsplan holds. The kernel closes that end however nsplan dies, SIGKILL included; the
  guardian then kills the program's whole group and removes the scratch directory. On a
  normal exit nsplan stops the guardian first. Linux's parent-death signal
  (``prctl(PR_SET_PDEATHSIG)``) is available too (``parent_death_signal=True``, checked
  against the ``getppid`` race) but off by default: it reaches only the direct child, not
  the translator and search that Fast Downward's driver starts, and setting it needs a
  ``preexec_fn``, which makes ``subprocess`` fork the whole nsplan process instead of using
  vfork: measured 8 ms more per start from a small process and 40 ms more from one holding
  500 MB (a loaded model), against about 5 ms for the guardian (docs/readme/proc.md).
- **Deadline.** A wall-clock limit; at the deadline the group is killed and the result says
  ``timed_out``. Waiting uses a pidfd on Linux, so the caller wakes the moment the program
  exits (``Popen.wait`` with a timeout polls with sleeps of up to 50 ms).
- **Memory.** ``memory_mb`` sets ``RLIMIT_AS`` in the child before it starts (this one does
  need a ``preexec_fn``).
- **Output** goes to unnamed temporary files, not pipes: a chatty program cannot block on a
  full pipe, no reader thread is needed, and nothing is left on disk even after a SIGKILL.
  The result keeps the last ``tail_bytes`` of each stream.
- **Scratch directory.** ``Workspace`` is a fresh temporary directory, removed on every exit
  path, for the program's input and output files, so concurrent calls cannot collide and
  nothing is written beside the user's files.

The library installs no signal handlers (no global state): a command-line entry point that
wants SIGTERM handled like Ctrl-C turns it into an exception (see ``nsplan.cli.signals``),
and the clean-up above then runs as the exception unwinds.

Linux's parent-death signal follows the *thread* that started the child: the runner waits
for the program in that same thread, so it never fires early. The guardian has one blind
spot: a process forked from nsplan without exec (``multiprocessing``'s fork start method)
inherits the pipe's write end, and while it lives the guardian does not wake.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Final

from nsplan.external.posix import child_setup, exit_code, read_tail, signal_group, wait_exit

__all__ = [
    "DEFAULT_TAIL_BYTES",
    "ManagedProcess",
    "ProcessResult",
    "Workspace",
    "child_setup",
    "run_process",
]

#: Bytes of each output stream kept in a result (the end of it).
DEFAULT_TAIL_BYTES: Final = 8 << 20
# select() cannot take a timeout beyond the platform's time_t: wait in slices of a day.
_MAX_WAIT_SLICE_S: Final = 86_400.0
# The guardian learns the group to kill from its first line, then waits for end-of-file.
_GUARDIAN_SCRIPT: Final = (
    'read pgid && { read _ ; kill -9 -"$pgid" 2>/dev/null; }; [ -n "$1" ] && rm -rf -- "$1"'
)


@dataclass(frozen=True, slots=True)
class ProcessResult:
    """How a program run ended and the end of what it printed.

    ``returncode`` is ``None`` when nsplan killed the program at its deadline
    (``timed_out``); a negative code is a signal that killed it. ``stdout`` and ``stderr``
    are the last ``tail_bytes`` of each stream, decoded as UTF-8 with replacement.
    """

    argv: tuple[str, ...]
    returncode: int | None
    timed_out: bool
    stdout: str
    stderr: str
    wall_time_s: float

    def tail(self, lines: int = 25) -> str:
        """Return the last ``lines`` lines of stderr, or of stdout when stderr is empty."""
        text = self.stderr.strip() or self.stdout.strip()
        return "\n".join(text.splitlines()[-lines:])

    def to_record(self) -> dict[str, object]:
        """Return a JSON-able record: the command, how it ended and the end of its output."""
        return {
            "argv": list(self.argv),
            "returncode": self.returncode,
            "timed_out": self.timed_out,
            "wall_time_s": self.wall_time_s,
            "output_tail": self.tail(),
        }


class ManagedProcess:
    """A started program, owned by the ``with`` block that started it.

    Leaving the block (by any path) kills the program's whole process group and reaps it.
    Use ``run_process`` for a run to completion; use this directly for a server that runs
    while the caller works (``wait``, ``poll``, ``stop(grace_s)``).
    """

    def __init__(
        self,
        argv: Sequence[str],
        *,
        cwd: str | os.PathLike[str],
        env: Mapping[str, str] | None = None,
        memory_mb: int | None = None,
        die_with_parent: bool = True,
        parent_death_signal: bool = False,
        scratch: str | os.PathLike[str] | None = None,
        tail_bytes: int = DEFAULT_TAIL_BYTES,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if memory_mb is not None and memory_mb <= 0:
            raise ValueError(f"memory_mb must be positive, got {memory_mb}")
        self.argv = tuple(str(a) for a in argv)
        self._cwd = Path(cwd)
        self._env = None if env is None else dict(env)
        self._memory_mb = memory_mb
        self._die_with_parent = die_with_parent
        self._parent_death_signal = parent_death_signal
        self._scratch = None if scratch is None else Path(scratch)
        self._tail_bytes = tail_bytes
        self._clock = clock
        self._proc: subprocess.Popen[bytes] | None = None
        self._guardian: subprocess.Popen[bytes] | None = None
        self._guard_fd: int | None = None
        self._out: IO[bytes] | None = None
        self._err: IO[bytes] | None = None
        self._started = 0.0
        self._ended: float | None = None
        self._timed_out = False
        self._returncode: int | None = None
        self._final_output: tuple[str, str] | None = None

    # -- lifetime --------------------------------------------------------------------------

    def __enter__(self) -> ManagedProcess:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def start(self) -> None:
        """Start the program; raise ``OSError`` if it cannot be executed."""
        if self._proc is not None:
            raise RuntimeError("this process was already started")
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile()
        try:
            if self._die_with_parent:
                self._start_guardian()  # first, so that no moment is left unguarded
            self._started = self._clock()
            self._proc = subprocess.Popen(
                self.argv,
                cwd=self._cwd,
                env=self._env,
                stdin=subprocess.DEVNULL,
                stdout=self._out,
                stderr=self._err,
                start_new_session=True,
                preexec_fn=child_setup(self._parent_death_signal, self._memory_mb),
            )
            if self._guard_fd is not None:
                os.write(self._guard_fd, f"{self._proc.pid}\n".encode())
        except BaseException:
            self.stop()
            raise

    def _start_guardian(self) -> None:
        read_fd, write_fd = os.pipe()  # both ends are close-on-exec in this process
        self._guard_fd = write_fd
        try:
            self._guardian = subprocess.Popen(
                ["/bin/sh", "-c", _GUARDIAN_SCRIPT, "nsplan-guard", self._scratch or ""],
                stdin=read_fd,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        finally:
            os.close(read_fd)

    def stop(self, grace_s: float = 0.0) -> None:
        """Stop the program's whole group (SIGTERM first if ``grace_s`` > 0), reap it.

        Safe to call more than once and after the program exited on its own. The guardian
        gets SIGKILL before the program is reaped (once sent, it runs no more code), so it
        can never signal a process group id the system has since given to someone else; it
        is reaped last, so waiting for it to die is not on the caller's critical path.
        """
        proc = self._proc
        if proc is not None and proc.returncode is None and grace_s > 0 and self.poll() is None:
            signal_group(proc.pid, signal.SIGTERM)
            self.wait(grace_s)
        guardian, self._guardian = self._guardian, None
        if guardian is not None:
            guardian.kill()
        if self._guard_fd is not None:
            os.close(self._guard_fd)
            self._guard_fd = None
        if proc is not None and proc.returncode is None:
            signal_group(proc.pid, signal.SIGKILL)
            self._returncode = proc.wait()
            if self._ended is None:
                self._ended = self._clock()
        if guardian is not None:
            guardian.wait()
        if self._out is not None and self._err is not None:
            # The group is dead: nothing writes any more. Keep the tails, drop the files.
            self._final_output = self._read_output()
            self._out.close()
            self._err.close()
            self._out = self._err = None

    # -- waiting ---------------------------------------------------------------------------

    @property
    def pid(self) -> int:
        """Return the program's process id, which is also its process group id."""
        if self._proc is None:
            raise RuntimeError("the process was not started")
        return self._proc.pid

    def poll(self) -> int | None:
        """Return the exit code if the program has exited (without reaping it), else None."""
        return self._returncode if self._exited(0.0) else None

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait up to ``timeout_s`` seconds (None or infinite: no limit) for the program.

        Returns whether it exited. The program is not reaped here (``stop`` does that), so
        its process group id stays reserved for the clean-up.
        """
        return self._exited(timeout_s)

    def _exited(self, timeout_s: float | None) -> bool:
        proc = self._proc
        if proc is None:
            raise RuntimeError("the process was not started")
        if proc.returncode is not None or self._returncode is not None:
            return True
        end = None if timeout_s is None or math.isinf(timeout_s) else time.monotonic() + timeout_s
        while True:
            left = _MAX_WAIT_SLICE_S if end is None else max(end - time.monotonic(), 0.0)
            if wait_exit(proc.pid, min(left, _MAX_WAIT_SLICE_S)):
                info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
                if info is not None:
                    self._ended = self._clock()
                    self._returncode = exit_code(info)
                    return True
            if end is not None and time.monotonic() >= end:
                return False

    def result(self) -> ProcessResult:
        """Return the outcome so far (after ``wait``; final after ``stop``)."""
        end = self._ended if self._ended is not None else self._clock()
        if self._final_output is not None:
            stdout, stderr = self._final_output
        else:
            stdout, stderr = self._read_output()
        return ProcessResult(
            argv=self.argv,
            returncode=None if self._timed_out else self._returncode,
            timed_out=self._timed_out,
            stdout=stdout,
            stderr=stderr,
            wall_time_s=end - self._started,
        )

    def _read_output(self) -> tuple[str, str]:
        return read_tail(self._out, self._tail_bytes), read_tail(self._err, self._tail_bytes)

    def mark_timed_out(self) -> None:
        """Record that the caller gave up on the program at its deadline."""
        self._timed_out = True


def run_process(
    argv: Sequence[str],
    *,
    cwd: str | os.PathLike[str],
    timeout_s: float | None = None,
    memory_mb: int | None = None,
    env: Mapping[str, str] | None = None,
    die_with_parent: bool = True,
    parent_death_signal: bool = False,
    scratch: str | os.PathLike[str] | None = None,
    tail_bytes: int = DEFAULT_TAIL_BYTES,
) -> ProcessResult:
    """Run ``argv`` in ``cwd`` to completion or until ``timeout_s`` wall seconds pass.

    At the deadline the whole process group is killed and the result has ``timed_out``
    set and no return code. ``timeout_s`` of None or infinity means no limit. ``env`` is the
    program's whole environment (default: nsplan's). ``scratch`` names a directory the
    guardian removes should nsplan die while the program runs. Raises ``OSError`` when the
    program cannot be started (missing, not executable).
    """
    with ManagedProcess(
        argv,
        cwd=cwd,
        env=env,
        memory_mb=memory_mb,
        die_with_parent=die_with_parent,
        parent_death_signal=parent_death_signal,
        scratch=scratch,
        tail_bytes=tail_bytes,
    ) as process:
        if not process.wait(timeout_s):
            process.mark_timed_out()
        process.stop()
        return process.result()


class Workspace:
    """A fresh temporary directory for one external call, removed on every exit path.

    ``run`` starts programs inside it and tells their guardian to remove it too, so even a
    SIGKILL of nsplan leaves no directory behind.
    """

    def __init__(self, prefix: str = "nsplan-", root: str | os.PathLike[str] | None = None) -> None:
        self._prefix = prefix
        self._root = None if root is None else Path(root)
        self._path: Path | None = None

    @property
    def path(self) -> Path:
        """Return the directory (only inside the ``with`` block)."""
        if self._path is None:
            raise RuntimeError("the workspace is not open")
        return self._path

    def __enter__(self) -> Workspace:
        self._path = Path(tempfile.mkdtemp(prefix=self._prefix, dir=self._root))
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        path, self._path = self._path, None
        if path is not None:
            shutil.rmtree(path, ignore_errors=True)

    def write(self, name: str, text: str) -> Path:
        """Write ``text`` (UTF-8) to ``name`` inside the workspace; return its path."""
        target = self.path / name
        target.write_text(text, encoding="utf-8")
        return target

    def run(
        self,
        argv: Sequence[str],
        *,
        timeout_s: float | None = None,
        memory_mb: int | None = None,
        env: Mapping[str, str] | None = None,
        tail_bytes: int = DEFAULT_TAIL_BYTES,
    ) -> ProcessResult:
        """Run ``argv`` with the workspace as its working directory (see ``run_process``)."""
        return run_process(
            argv,
            cwd=self.path,
            timeout_s=timeout_s,
            memory_mb=memory_mb,
            env=env,
            scratch=self.path,
            tail_bytes=tail_bytes,
        )
