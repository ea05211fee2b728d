"""External programs: one process runner, the lookup of files inside wheels, and VAL.

Everything nsplan runs outside its own process goes through ``run_process`` (or a
``Workspace``, a scratch directory that is removed on every exit path), so deadlines,
process-group clean-up and the parent-death guarantee are written once::

    with Workspace(prefix="nsplan-fd-") as ws:
        ws.write("domain.pddl", text)
        result = ws.run([python, driver, ...], timeout_s=10.0)
        if result.timed_out: ...

The VAL adapter (``find_val``, ``run_val``) lives here too: it is a client of an external
tool, not model code.
"""

from nsplan.external.process import ManagedProcess, ProcessResult, Workspace, run_process
from nsplan.external.val import ValVerdict, find_val, read_verdict, run_val
from nsplan.external.wheels import find_wheel_file, wheel_installed

__all__ = [
    "ManagedProcess",
    "ProcessResult",
    "ValVerdict",
    "Workspace",
    "find_val",
    "find_wheel_file",
    "read_verdict",
    "run_process",
    "run_val",
    "wheel_installed",
]
