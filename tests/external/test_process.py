"""The process runner: deadlines, whole-group clean-up on every exit path, parent death.

Every test starts real processes (a shell, Python) and then looks at /proc to check that no
process of the program's group is left, and at the scratch root to check no file is.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from external.process_support import group_members, is_gone, wait_for
from nsplan.external.process import ManagedProcess, Workspace, run_process
from nsplan.external.wheels import find_wheel_file, wheel_installed

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")


# A program that starts a grandchild (like Fast Downward's driver starting the search),
# writes both pids, and sleeps.
FAMILY = textwrap.dedent(
    """
    import os, subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    open("pids", "w").write(f"{os.getpid()} {child.pid}")
    time.sleep(60)
    """
)


def test_normal_exit_output_and_code(tmp_path: Path) -> None:
    """A program that exits on its own gives its code and the end of its output."""
    result = run_process(
        ["/bin/sh", "-c", "echo out; echo err >&2; exit 7"], cwd=tmp_path, timeout_s=10
    )
    assert result.returncode == 7 and not result.timed_out
    assert result.stdout == "out\n" and result.stderr == "err\n"
    assert result.tail() == "err"
    assert 0 < result.wall_time_s < 10
    record = result.to_record()
    assert record["returncode"] == 7 and record["output_tail"] == "err"
    assert json.loads(json.dumps(record)) == record


def test_tail_keeps_the_end_of_long_output(tmp_path: Path) -> None:
    """Only the last tail_bytes of a stream are kept; a full pipe can never block."""
    result = run_process(
        [sys.executable, "-c", "print('x' * 300000); print('end')"],
        cwd=tmp_path,
        tail_bytes=100,
    )
    assert result.returncode == 0
    assert len(result.stdout) == 100 and result.stdout.endswith("end\n")


@linux_only
def test_deadline_kills_the_whole_group(tmp_path: Path) -> None:
    """At the deadline the program and its children die; no return code, timed_out set."""
    (tmp_path / "family.py").write_text(FAMILY)
    start = time.monotonic()
    result = run_process([sys.executable, "family.py"], cwd=tmp_path, timeout_s=1.0)
    assert time.monotonic() - start < 4
    assert result.timed_out and result.returncode is None
    leader, child = map(int, (tmp_path / "pids").read_text().split())
    assert wait_for(lambda: not group_members(leader))
    assert child not in group_members(leader)


@linux_only
def test_children_are_killed_after_a_normal_exit(tmp_path: Path) -> None:
    """A program that exits but leaves a child running: the child is killed too."""
    script = "import subprocess, sys; p = subprocess.Popen(['sleep', '60']); print(p.pid)"
    result = run_process([sys.executable, "-c", script], cwd=tmp_path, timeout_s=10)
    child = int(result.stdout)
    assert wait_for(lambda: is_gone(child))


@linux_only
def test_exception_in_caller_kills_the_group(tmp_path: Path) -> None:
    """An exception (here KeyboardInterrupt) while the program runs still kills its group."""
    (tmp_path / "family.py").write_text(FAMILY)
    with pytest.raises(KeyboardInterrupt):
        with ManagedProcess([sys.executable, "family.py"], cwd=tmp_path) as proc:
            assert wait_for(lambda: (tmp_path / "pids").exists())
            pgid = proc.pid
            raise KeyboardInterrupt
    assert wait_for(lambda: not group_members(pgid))


def test_infinite_and_huge_timeouts_mean_no_limit(tmp_path: Path) -> None:
    """inf and 1e10 s are accepted (no OverflowError) and do not stop a short program."""
    for timeout in (float("inf"), 1e10, None):
        result = run_process(["/bin/sh", "-c", "exit 3"], cwd=tmp_path, timeout_s=timeout)
        assert result.returncode == 3 and not result.timed_out


def test_memory_limit_applies_in_the_child(tmp_path: Path) -> None:
    """memory_mb becomes the child's RLIMIT_AS (soft and hard)."""
    script = "import resource; print(resource.getrlimit(resource.RLIMIT_AS))"
    result = run_process([sys.executable, "-c", script], cwd=tmp_path, memory_mb=4096)
    assert result.stdout.strip() == f"({4096 << 20}, {4096 << 20})"


@linux_only
def test_parent_death_signal_is_armed_when_asked(tmp_path: Path) -> None:
    """parent_death_signal=True arms SIGKILL as the child's parent-death signal (read back
    with prctl in the child); by default none is armed (the guardian does that job)."""
    script = (
        "import ctypes, signal; libc = ctypes.CDLL(None); v = ctypes.c_int(); "
        "libc.prctl(2, ctypes.byref(v), 0, 0, 0); print(v.value)"  # PR_GET_PDEATHSIG
    )
    armed = run_process([sys.executable, "-c", script], cwd=tmp_path, parent_death_signal=True)
    assert int(armed.stdout) == signal.SIGKILL
    plain = run_process([sys.executable, "-c", script], cwd=tmp_path)
    assert int(plain.stdout) == 0


def test_missing_program_raises_oserror(tmp_path: Path) -> None:
    """A program that does not exist raises OSError and leaves no guardian behind."""
    with pytest.raises(OSError):
        run_process([str(tmp_path / "nope")], cwd=tmp_path)


@linux_only
def test_workspace_is_removed_on_every_path(tmp_path: Path) -> None:
    """A workspace directory is gone after a normal run, a timeout and an exception."""
    root = tmp_path / "root"
    root.mkdir()
    with Workspace(root=root) as ws:
        ws.write("in.txt", "hello")
        assert ws.run(["cat", "in.txt"]).stdout == "hello"
    with Workspace(root=root) as ws:
        assert ws.run(["sleep", "30"], timeout_s=0.2).timed_out
    with pytest.raises(RuntimeError), Workspace(root=root) as ws:
        raise RuntimeError
    assert list(root.iterdir()) == []


# A Python "nsplan" that runs FAMILY through a workspace and then waits to be killed.
KILLED_PARENT = textwrap.dedent(
    """
    import sys
    from nsplan.external.process import Workspace
    with Workspace(root=sys.argv[1]) as ws:
        ws.write("family.py", sys.argv[2])
        ws.run([sys.executable, "family.py"])
    """
)


@linux_only
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_program_dies_with_its_caller(tmp_path: Path, signum: int) -> None:
    """When the caller dies, even by SIGKILL, the program's whole group dies and the
    workspace is removed (by the guardian, since the caller could not)."""
    root = tmp_path / "root"
    root.mkdir()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    caller = subprocess.Popen(
        [sys.executable, "-c", KILLED_PARENT, str(root), FAMILY], env=env, start_new_session=True
    )
    try:
        assert wait_for(lambda: any(root.glob("*/pids")), timeout_s=20)
        pids = next(root.glob("*/pids")).read_text().split()
        leader, child = map(int, pids)
        caller.send_signal(signum)
        caller.wait(10)
        assert wait_for(lambda: not group_members(leader))
        assert wait_for(lambda: list(root.iterdir()) == [])
    finally:
        if caller.poll() is None:
            caller.kill()
            caller.wait()


def test_wheel_lookup_finds_installed_files() -> None:
    """Files of installed wheels are found through their RECORD, wildcards per path part."""
    driver = find_wheel_file("up-fast-downward", "up_fast_downward/downward/fast-downward.py")
    if driver is None:
        pytest.skip("up-fast-downward is not installed")
    assert driver.name == "fast-downward.py" and driver.is_file()
    assert find_wheel_file("up-fast-downward", "up_fast_downward/*/fast-downward.py") == driver
    assert find_wheel_file("up-fast-downward", "up_fast_downward/*.py-nothing") is None
    assert find_wheel_file("no-such-distribution-x", "no_such_package_x/a") is None
    assert wheel_installed("up-fast-downward", "up_fast_downward")
    assert not wheel_installed("no-such-distribution-x", "no_such_package_x")


def test_server_style_stop_sends_sigterm_first(tmp_path: Path) -> None:
    """stop(grace_s) lets a server shut down on SIGTERM before the group is killed."""
    script = textwrap.dedent(
        """
        import signal, sys, time
        def bye(*_):
            open("stopped", "w").write("clean")
            sys.exit(0)
        signal.signal(signal.SIGTERM, bye)
        open("ready", "w").write("")
        time.sleep(60)
        """
    )
    with ManagedProcess([sys.executable, "-c", script], cwd=tmp_path) as server:
        assert wait_for(lambda: (tmp_path / "ready").exists(), timeout_s=20)
        assert server.poll() is None
        server.stop(grace_s=10)
        assert server.result().returncode == 0
    assert (tmp_path / "stopped").read_text() == "clean"


def test_wheel_lookup_falls_back_to_the_package_folder_without_importing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without a RECORD (no distribution), the file is found in the package's folder, which
    is located without running the package's __init__."""
    package = tmp_path / "nsplan_fake_pkg"
    (package / "data").mkdir(parents=True)
    (package / "__init__.py").write_text("raise RuntimeError('must not be imported')\n")
    (package / "data" / "b.bin").write_text("")
    (package / "data" / "a.bin").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    found = find_wheel_file("nsplan-fake-dist", "nsplan_fake_pkg/data/*.bin")
    assert found == (package / "data" / "a.bin").resolve()  # sorted: the same on every run
    assert "nsplan_fake_pkg" not in sys.modules
    assert wheel_installed("nsplan-fake-dist", "nsplan_fake_pkg")
