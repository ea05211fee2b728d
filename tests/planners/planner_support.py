"""Helpers for the planner tests: problem generators and a fake Fast Downward driver."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from nsplan.domains import get_domain
from nsplan.model import Task
from nsplan.pddl import load_task, parse_task

HERE = Path(__file__).parent
DATA = HERE / "data"
SHARED = HERE.parent / "data"
BLOCKS_DOMAIN = SHARED / "blocksworld" / "domain.pddl"

#: (domain folder, problem file) of the shared small fixtures and the real IPC instances.
SMALL = [
    ("blocksworld", "p01.pddl"),
    ("blocksworld", "p02.pddl"),
    ("gripper", "p01.pddl"),
    ("logistics", "p01.pddl"),
    ("lights", "p01.pddl"),
    ("briefcase", "p01.pddl"),
]
IPC = [
    ("ipc/blocksworld", "probBLOCKS-4-0.pddl"),
    ("ipc/blocksworld", "probBLOCKS-4-1.pddl"),
    ("ipc/blocksworld", "probBLOCKS-5-0.pddl"),
    ("ipc/gripper", "prob01.pddl"),
    ("ipc/gripper", "prob02.pddl"),
    ("ipc/barman", "pfile01-001.pddl"),
]


def shared_task(folder: str, problem: str) -> Task:
    """Load a task from tests/data/<folder>/."""
    return load_task(SHARED / folder / "domain.pddl", SHARED / folder / problem)


def blocks_task(problem_file: str) -> Task:
    """Load one of this folder's blocksworld problems (tests/planners/data/)."""
    return load_task(BLOCKS_DOMAIN, DATA / problem_file)


def blocksworld_task(n: int, seed: int) -> Task:
    """A random ``n``-block task of the classic IPC-2000 blocksworld (nsplan.domains)."""
    domain = get_domain("blocksworld")
    return parse_task(domain.domain_pddl, domain.generate(n, seed).problem_pddl)


FAKE_DRIVER = '''\
"""A stand-in for fast-downward.py: behaves as the JSON spec in $FAKE_FD_SPEC says."""
import json, os, subprocess, sys, time
spec = json.load(open(os.environ["FAKE_FD_SPEC"]))
if spec.get("argv_out"):
    json.dump({"argv": sys.argv[1:], "cwd": os.getcwd(),
               "files": sorted(os.listdir("."))}, open(spec["argv_out"], "w"))
for name, text in spec.get("plans", {}).items():
    open(name, "w").write(text)
sys.stdout.write(spec.get("stdout", ""))
sys.stderr.write(spec.get("stderr", ""))
sys.stdout.flush(); sys.stderr.flush()
if spec.get("child_pid_out"):
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    open(spec["child_pid_out"], "w").write(str(child.pid))
time.sleep(spec.get("sleep", 0))
sys.exit(spec.get("exit", 0))
'''


def write_fake_driver(folder: Path) -> Path:
    """Write the fake driver script into ``folder`` and return its path."""
    path = folder / "fake-fast-downward.py"
    path.write_text(FAKE_DRIVER)
    return path


def fake_environ(folder: Path, **spec: object) -> dict[str, str]:
    """Write a behaviour spec for the fake driver; return the environment that selects it."""
    spec_path = folder / "spec.json"
    spec_path.write_text(json.dumps(spec))
    return {"FAKE_FD_SPEC": str(spec_path), "PATH": "/usr/bin:/bin"}


PYTHON = sys.executable
