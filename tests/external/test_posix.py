"""The system calls under the process runner, each on a real child or file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile

from nsplan.external.posix import child_setup, exit_code, read_tail, signal_group, wait_exit


def test_no_setup_is_needed_without_a_limit_or_a_death_signal() -> None:
    """Without a preexec function subprocess can use vfork (the fast start)."""
    assert child_setup(False, None) is None
    assert child_setup(False, 64) is not None


def test_exit_code_and_signal_are_told_apart() -> None:
    """An exit status is positive; a death by signal is minus the signal, as subprocess says."""
    for argv, expected in (
        ([sys.executable, "-c", "raise SystemExit(3)"], 3),
        ([sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"], -9),
    ):
        proc = subprocess.Popen(argv)
        assert wait_exit(proc.pid, 30.0)
        info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        assert info is not None
        assert exit_code(info) == expected
        proc.wait()


def test_waiting_for_a_running_child_times_out() -> None:
    """A child still running after the timeout is reported as not exited."""
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert not wait_exit(proc.pid, 0.05)
    finally:
        proc.kill()
        proc.wait()


def test_signalling_a_group_that_is_gone_is_quiet() -> None:
    """The clean-up may signal a group that already ended; that is not an error."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"], start_new_session=True)
    proc.wait()
    signal_group(proc.pid, signal.SIGKILL)


def test_read_tail_keeps_the_end() -> None:
    """Only the last bytes are kept, decoded with replacement; a closed file gives ""."""
    with tempfile.TemporaryFile() as f:
        f.write(b"abcdef\xff")
        assert read_tail(f, 3) == "ef\ufffd"
        f.close()
        assert read_tail(f, 3) == ""
    assert read_tail(None, 3) == ""
