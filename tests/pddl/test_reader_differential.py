"""nsplan's own PDDL reader against the reference reader (the ``pddl`` library's parser).

Both feed the same lifter (see ``tests/pddl_reference.py``), so equal tasks mean that the two
tokenizers and parsers read every file the same way.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import pytest

from nsplan.errors import PDDLError
from nsplan.model import EffectTemplate, Task
from nsplan.pddl import load_task
from pddl_reference import load_task_reference
from support import DATA

#: IPC files from AI-Planning/classical-domains whose licence allows redistribution (see
#: tests/data/corpus-sample/README.md for each file's origin and licence).
SAMPLE = DATA / "corpus-sample"
SAMPLE_PAIRS = [
    ("caldera-opt18", "p01.pddl"),
    ("caldera-opt18", "p03.pddl"),
    ("childsnack-opt14-strips", "child-snack_pfile01.pddl"),
    ("childsnack-opt14-strips", "child-snack_pfile02.pddl"),
    ("floortile-opt11-strips", "opt-p01-001.pddl"),
    ("visitall-opt11-strips", "problem02-full.pddl"),
    ("visitall-opt11-strips", "problem02-half.pddl"),
]
#: Optional: the ``classical/`` folder of a full classical-domains checkout, for a wider run.
CORPUS_ENV = "NSPLAN_CORPUS"


def _effect(effect: EffectTemplate) -> EffectTemplate:
    """The effect with its ``forall`` variables sorted by name.

    The library keeps a ``forall``'s variables in a set, so their printed order follows
    PYTHONHASHSEED; the order does not change what the effect means.
    """
    return replace(effect, params=tuple(sorted(effect.params, key=lambda p: p.name)))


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
            frozenset(_effect(e) for e in s.effects),
            s.cost,
            s.condition,
            frozenset(s.cost_terms),
        )
        for name, s in task.schemas.items()
    }
    d = task.domain
    return (
        (d.name, d.requirements, d.types, d.predicates, d.constants, d.functions, d.type_parents),
        frozenset(d.axioms),  # derived-predicate rules: the library reads them too
        schemas,
        (task.name, task.objects, task.init, frozenset(task.goal), task.goal_condition),
        (task.numeric, task.metric),
    )


def _pairs() -> list[tuple[Path, Path]]:
    pairs = []
    for domain in sorted(DATA.rglob("domain*.pddl")):
        if SAMPLE in domain.parents:
            continue  # the corpus sample has its own test, with named pairs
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


@pytest.mark.parametrize(("folder", "problem"), SAMPLE_PAIRS, ids=lambda x: x)
def test_both_readers_agree_on_the_corpus_sample(folder: str, problem: str) -> None:
    """Each IPC problem of the shipped corpus sample reads to the same Task through both
    readers (typing, constants, negative preconditions, conditional and universally
    quantified effects, equality, action costs)."""
    domain = SAMPLE / folder / "domain.pddl"
    theirs = load_task_reference(domain, SAMPLE / folder / problem)
    assert _canonical(theirs) == _canonical(load_task(domain, SAMPLE / folder / problem))


def test_the_corpus_sample_is_complete() -> None:
    """Every sample file is tested, and every tested file is shipped with its README entry."""
    shipped = {(p.parent.name, p.name) for p in SAMPLE.glob("*/*.pddl") if p.name != "domain.pddl"}
    assert shipped == set(SAMPLE_PAIRS)
    readme = (SAMPLE / "README.md").read_text()
    for folder, problem in SAMPLE_PAIRS:
        assert f"`{folder}/{problem}`" in readme and f"`{folder}/domain.pddl`" in readme


def _corpus() -> Path:
    root = os.environ.get(CORPUS_ENV)
    if not root:
        pytest.skip(f"set {CORPUS_ENV} to the classical/ folder of classical-domains")
    path = Path(root)
    assert path.is_dir(), f"{CORPUS_ENV}={root} is not a folder"
    return path


@pytest.mark.parametrize(
    "name", ["blocks", "gripper", "logistics00", "depot", "satellite", "tpp", "rovers"]
)
def test_both_readers_agree_on_a_full_corpus_copy(name: str) -> None:
    """With a full corpus copy named, the first problem of more IPC domains reads the same."""
    folder = _corpus() / name
    problem = sorted(p for p in folder.glob("*.pddl") if "domain" not in p.name)[0]
    theirs = load_task_reference(folder / "domain.pddl", problem)
    assert _canonical(theirs) == _canonical(load_task(folder / "domain.pddl", problem))
