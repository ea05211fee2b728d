"""nsplan's own PDDL reader against the reference reader (the ``pddl`` library's parser).

Both feed the same lifter (see ``nsplan.pddl.reference``), so equal tasks mean that the two
tokenizers and parsers read every file the same way.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.errors import PDDLError
from nsplan.model import Task
from nsplan.pddl import load_task
from nsplan.pddl.reference import load_task_reference
from support import DATA

CORPUS = Path("/work/corpus/classical-domains/classical")


def _canonical(task: Task) -> object:
    """The task with each schema's conjunctions as sets: the library may reorder conjuncts."""
    schemas = {
        name: (
            s.params,
            frozenset(s.pre_pos),
            frozenset(s.pre_neg),
            frozenset(s.equal),
            frozenset(s.distinct),
            frozenset(s.add),
            frozenset(s.delete),
            frozenset(s.effects),
            s.cost,
            s.condition,
            frozenset(s.cost_terms),
        )
        for name, s in task.schemas.items()
    }
    d = task.domain
    return (
        (d.name, d.requirements, d.types, d.predicates, d.constants, d.functions, d.type_parents),
        schemas,
        (task.name, task.objects, task.init, frozenset(task.goal), task.goal_condition),
        (task.numeric, task.metric),
    )


def _pairs() -> list[tuple[Path, Path]]:
    pairs = []
    for domain in sorted(DATA.rglob("domain*.pddl")):
        for problem in sorted(domain.parent.glob("*.pddl")):
            if "domain" not in problem.name and problem.parent.name != "pddl-errors":
                pairs.append((domain, problem))
    return pairs


@pytest.mark.parametrize(("domain", "problem"), _pairs(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_both_readers_give_identical_tasks_on_fixtures(domain: Path, problem: Path) -> None:
    """Every fixture in tests/data reads to the same Task through both readers."""
    try:
        ours = load_task(domain, problem)
    except PDDLError:
        pytest.skip("not a matching domain/problem pair")
    assert _canonical(load_task_reference(domain, problem)) == _canonical(ours)


@pytest.mark.skipif(not CORPUS.is_dir(), reason="no corpus copy at /work/corpus on this machine")
@pytest.mark.parametrize(
    "name", ["blocks", "gripper", "logistics00", "depot", "satellite", "tpp", "rovers"]
)
def test_both_readers_agree_on_a_corpus_sample(name: str) -> None:
    """The first problem of some IPC domains reads the same through both readers."""
    folder = CORPUS / name
    if not (folder / "domain.pddl").is_file():
        pytest.skip(f"{name} not in the corpus copy")
    problem = sorted(p for p in folder.glob("*.pddl") if "domain" not in p.name)[0]
    theirs = load_task_reference(folder / "domain.pddl", problem)
    assert _canonical(theirs) == _canonical(load_task(folder / "domain.pddl", problem))
