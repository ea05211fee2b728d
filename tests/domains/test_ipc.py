"""Real IPC files: the classic domains in the registry are the IPC texts, and IPC problems solve."""

from __future__ import annotations

from pathlib import Path

import pytest
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from nsplan.domains import get_domain
from nsplan.errors import PlannerNotFoundError
from nsplan.model import validate
from nsplan.pddl import load_task
from nsplan.planners import Budget, make_planner

IPC = Path(__file__).parent.parent / "data" / "ipc"

#: registry name -> real IPC problems kept in tests/data/ipc/<name>/ (see its README)
IPC_PROBLEMS = {
    "blocksworld": ["probBLOCKS-4-0", "probBLOCKS-4-1", "probBLOCKS-5-0"],
    "gripper": ["prob01", "prob02"],
    "barman": ["pfile01-001"],
}
CASES = [(d, p) for d, problems in IPC_PROBLEMS.items() for p in problems]


@pytest.mark.parametrize("name", list(IPC_PROBLEMS))
def test_registry_domain_is_the_ipc_file(name: str) -> None:
    """The classic registry entries ship the IPC domain text byte for byte."""
    assert get_domain(name).domain_pddl == (IPC / name / "domain.pddl").read_text()


@pytest.mark.parametrize(("name", "problem"), CASES)
def test_ipc_files_parse_with_the_pddl_library(name: str, problem: str) -> None:
    """The IPC files parse with the pddl library once keywords are lower-cased.

    PDDL is case-insensitive, but the library only accepts lower-case keywords (``:init``),
    and the IPC-2000 blocksworld problems are written in upper case (``:INIT``, ``AND``).
    """
    DomainParser()((IPC / name / "domain.pddl").read_text().lower())
    ProblemParser()((IPC / name / f"{problem}.pddl").read_text().lower())


@pytest.mark.parametrize(("name", "problem"), CASES)
def test_ipc_problem_loads_and_solves(name: str, problem: str) -> None:
    """nsplan loads each real IPC problem and lama-first solves it with a valid plan."""
    try:
        planner = make_planner("fd", alias="lama-first")
    except PlannerNotFoundError as exc:
        pytest.skip(f"Fast Downward not installed: {exc}")
    task = load_task(IPC / name / "domain.pddl", IPC / name / f"{problem}.pddl")
    result = planner.solve(task, Budget(time_s=10.0))
    assert result.status.solved and result.plan is not None
    assert validate(task, result.plan).valid


@pytest.mark.parametrize("name", list(IPC_PROBLEMS))
def test_generated_classic_problems_use_the_ipc_vocabulary(name: str) -> None:
    """Generated classic problems declare the IPC domain and only its predicates."""
    d = get_domain(name)
    domain = DomainParser()(d.domain_pddl.lower())
    predicates = {str(p.name) for p in domain.predicates}
    p = d.generate(4, 0, 0)
    assert f"(:domain {d.pddl_domain_name})" in p.problem_pddl
    assert {pred for pred, _ in (*p.init, *p.goal)} <= predicates
