"""Signals to `nsplan solve`: the planner's whole process group and temp folder go with it.

Each test starts the real command line (`python -m nsplan solve`) on a problem that blind
A* cannot finish in the test's time, waits until Fast Downward's search is running, sends
a signal to nsplan, and checks from /proc that no process of the planner's group survives
and that the temporary folder is gone. SIGINT was already clean before; SIGTERM and SIGHUP
left the driver and search running (reparented to init) and the folder behind; SIGKILL
cannot be handled, so the process runner's parent-death signal and guardian do the work.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from external.process_support import children_of, cmdline, group_members, wait_for
from planners.planner_support import BLOCKS_DOMAIN, DATA

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc"),
]


def _src() -> str:
    import nsplan

    return str(Path(nsplan.__file__).resolve().parent.parent)


@pytest.mark.parametrize(
    "signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT, signal.SIGKILL], ids=lambda s: s.name
)
def test_signal_to_solve_leaves_no_process_and_no_temp_dir(
    fd_driver: Path, tmp_path: Path, signum: signal.Signals
) -> None:
    """After the signal, nothing of the planner's group runs and its temp dir is removed."""
    tmp_root = tmp_path / "tmp"
    tmp_root.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp_root), "PYTHONPATH": _src()}
    argv = [
        sys.executable,
        "-m",
        "nsplan",
        "solve",
        str(BLOCKS_DOMAIN),
        str(DATA / "blocks-14-hard.pddl"),
        "--search",
        "astar(blind())",
        "--time-limit",
        "120",
        "--fast-downward",
        str(fd_driver),
    ]
    nsplan = subprocess.Popen(
        argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        drivers: list[int] = []

        def search_running() -> bool:
            drivers[:] = [p for p in children_of(nsplan.pid) if "fast-downward" in cmdline(p)]
            return bool(drivers) and any(
                "bin/downward" in cmdline(p) for p in group_members(drivers[0])
            )

        assert wait_for(search_running, timeout_s=60), "the search never started"
        driver = drivers[0]
        assert [p.name for p in tmp_root.iterdir() if p.name.startswith("nsplan-fd-")]
        nsplan.send_signal(signum)
        _, stderr = nsplan.communicate(timeout=20)
        expected = -signal.SIGKILL if signum == signal.SIGKILL else 128 + signum
        assert nsplan.returncode == expected, stderr
        assert b"Traceback" not in stderr
        assert wait_for(lambda: not group_members(driver)), group_members(driver)
        assert wait_for(lambda: not list(tmp_root.glob("nsplan-*"))), list(tmp_root.iterdir())
    finally:
        if nsplan.poll() is None:
            nsplan.kill()
            nsplan.wait()
