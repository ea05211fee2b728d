"""Problem suites from files: the sweep's problems read from a folder instead of generated.

``--suite planbench:DIR`` reads one of PlanBench's instance sets (Valmeekam et al.,
karthikv792/LLMs-Planning, ``plan-bench/instances/``), which the user has fetched; nothing
is downloaded. PlanBench's layout is a domain folder holding ``generated_domain.pddl`` and
instance folders of ``instance-N.pddl`` files (``generated_basic`` is the set its configs
evaluate, ``generated`` the generalisation set, ``mystery/`` an obfuscated domain with its
own sets). DIR may be the domain folder (its ``generated_basic`` set is taken) or one
instance folder (the domain file is the one next to it or one level up).

Every file is read and parsed when the sweep is configured, so a folder in another layout or
a malformed instance is refused with one error before a run directory is made. Problems go
to the workers as text, so a Dask worker on another machine needs no copy of the folder.
A suite problem's ``n`` is its number of objects (PlanBench's Blocksworld: blocks) and its
index the ``N`` of ``instance-N.pddl``.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError, NsplanError

if TYPE_CHECKING:
    from nsplan.model import Domain

__all__ = ["ProblemSuite", "SuiteProblem", "parse_suite"]

#: The instance set PlanBench's configs evaluate (``instance_dir``), taken for a domain folder.
DEFAULT_SET = "generated_basic"
DOMAIN_FILE = "generated_domain.pddl"
_INSTANCE = re.compile(r"instance-(\d+)\.pddl")
#: Suite kinds ``--suite`` takes (KIND:DIR).
SUITE_KINDS = ("planbench",)


@dataclass(frozen=True, slots=True)
class SuiteProblem:
    """One instance file: its index, size (objects), path, text and content hash."""

    index: int
    n: int
    path: str
    problem_pddl: str
    problem_hash: str


@dataclass(frozen=True, slots=True)
class ProblemSuite:
    """A domain and its instance files, read once; ``label`` names it in records."""

    kind: str
    label: str
    domain_file: str
    domain_pddl: str
    problems: tuple[SuiteProblem, ...]
    #: The benchmark domain ``nsplan.domains.identify`` recognises (None: no shipped examples
    #: or translators; the methods build their examples from the task).
    benchmark: str | None

    def sizes(self) -> tuple[int, ...]:
        """Return the sizes (object counts) present, ascending."""
        return tuple(sorted({p.n for p in self.problems}))

    def at(self, n: int, limit: int) -> tuple[SuiteProblem, ...]:
        """Return the first ``limit`` problems of size ``n``, by instance number."""
        return tuple(p for p in self.problems if p.n == n)[:limit]

    def content_hash(self) -> str:
        """Hash the domain and every instance: an edited folder is another suite."""
        h = hashlib.sha256(self.domain_pddl.encode())
        for p in self.problems:
            h.update(f"\n{p.index}:{p.problem_hash}".encode())
        return h.hexdigest()[:16]

    def to_record(self) -> dict[str, Any]:
        """Return what identifies the suite in run.json and the item configuration."""
        return {
            "kind": self.kind,
            "label": self.label,
            "domain_file": self.domain_file,
            "problems": len(self.problems),
            "benchmark": self.benchmark,
            "content_hash": self.content_hash(),
        }


def parse_suite(text: str) -> ProblemSuite:
    """Read ``KIND:DIR`` (``planbench:DIR``); raise ConfigError naming what is wrong."""
    kind, sep, folder = text.partition(":")
    if not sep or kind not in SUITE_KINDS or not folder:
        raise ConfigError(
            f"--suite {text!r}: give KIND:DIR with KIND one of {', '.join(SUITE_KINDS)}, "
            "e.g. planbench:LLMs-Planning/plan-bench/instances/blocksworld"
        )
    return _planbench(Path(folder).expanduser())


def _planbench(folder: Path) -> ProblemSuite:
    instances, domain_file = _planbench_layout(folder)
    from nsplan.domains import identify
    from nsplan.pddl import parse_domain

    domain_pddl = _read(domain_file)
    try:
        domain = parse_domain(domain_pddl, source=domain_file)
    except NsplanError as exc:
        raise ConfigError(f"--suite: {domain_file}: not a PDDL domain: {exc}") from exc
    problems = tuple(_problem(domain, index, path) for index, path in instances)
    domain_dir = domain_file.parent.name
    label = f"planbench-{domain_dir}"
    if instances[0][1].parent.name != DEFAULT_SET:
        label += f"-{instances[0][1].parent.name}"
    return ProblemSuite(
        "planbench", label, str(domain_file), domain_pddl, problems, identify(domain)
    )


def _planbench_layout(folder: Path) -> tuple[list[tuple[int, Path]], Path]:
    """Return the instance files (by number) and the domain file of a PlanBench folder."""
    layout = (
        f"--suite planbench:{folder}: not PlanBench's layout (a folder with {DOMAIN_FILE} and "
        f"instance folders of instance-N.pddl files, or one such instance folder)"
    )
    if not folder.is_dir():
        raise ConfigError(f"--suite planbench:{folder}: no such folder")
    instances = _instances(folder)
    if not instances:
        if not (folder / DOMAIN_FILE).is_file():
            raise ConfigError(layout)
        sets = sorted(d.name for d in folder.iterdir() if d.is_dir() and _instances(d))
        if DEFAULT_SET in sets:
            sets = [DEFAULT_SET]
        if len(sets) != 1:
            named = ", ".join(str(folder / s) for s in sets) if sets else "none found"
            raise ConfigError(f"{layout}; name one instance folder: {named}")
        folder = folder / sets[0]
        instances = _instances(folder)
    for candidate in (folder / DOMAIN_FILE, folder.parent / DOMAIN_FILE):
        if candidate.is_file():
            return instances, candidate.resolve()
    raise ConfigError(f"{layout}: no {DOMAIN_FILE} in {folder} or {folder.parent}")


def _instances(folder: Path) -> list[tuple[int, Path]]:
    found = []
    for path in folder.iterdir():
        m = _INSTANCE.fullmatch(path.name)
        if m and path.is_file():
            found.append((int(m.group(1)), path.resolve()))
    return sorted(found)


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--suite: cannot read {path}: {exc}") from exc


def _problem(domain: Domain, index: int, path: Path) -> SuiteProblem:
    from nsplan.model import problem_hash
    from nsplan.pddl import parse_problem

    text = _read(path)
    try:
        task = parse_problem(domain, text, source=path)
    except NsplanError as exc:
        raise ConfigError(f"--suite: {path}: not a problem of {domain.name}: {exc}") from exc
    n = len(task.objects) - len(domain.constants)
    return SuiteProblem(index, n, str(path), text, problem_hash(task))
