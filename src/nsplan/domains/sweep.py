"""Write problem sets to disk: one size of one domain, or the paper's whole sweep.

A problem set is a folder holding ``domain.pddl`` and, per problem, ``<name>.pddl`` and
``<name>.json`` (the record of ``GeneratedProblem.to_record``), so every folder can be handed
to a planner as it is. The sweep writes ``<out>/<domain>/n<NN>/`` per domain and size plus
``<out>/manifest.json`` listing them, which is what a benchmark run reads instead of
scanning directories.

Files are written as UTF-8 with ``\\n`` line ends and JSON with sorted keys, so the same
problems are the same bytes on every platform.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem
from nsplan.domains.registry import paper_domains
from nsplan.errors import ConfigError

#: Problems per domain and size in the paper's experiments.
PAPER_COUNT = 30

#: The most problems one set may hold (each is two files).
MAX_COUNT = 10_000

#: Computes the minimal plan length of a problem, or ``None`` when it is not known.
LengthFn = Callable[[BenchmarkDomain, GeneratedProblem], int | None]


@dataclass(frozen=True, slots=True)
class ProblemSet:
    """What was written for one domain and size."""

    domain: str
    n: int
    directory: Path
    names: tuple[str, ...]
    minimal_plan_lengths: tuple[int | None, ...]


def generate_set(
    domain: BenchmarkDomain, n: int, count: int, seed: int = 0, start: int = 0
) -> tuple[GeneratedProblem, ...]:
    """Generate problems ``start .. start + count - 1`` of size ``n`` for ``seed``."""
    _check_count(count)
    return tuple(domain.generate(n, seed, i) for i in range(start, start + count))


def _check_count(count: int) -> None:
    if not 1 <= count <= MAX_COUNT:
        raise ConfigError(f"count must be between 1 and {MAX_COUNT}, got {count}")


def write_set(
    domain: BenchmarkDomain,
    n: int,
    count: int,
    out: Path,
    seed: int = 0,
    lengths: LengthFn | None = None,
) -> ProblemSet:
    """Write ``count`` problems of size ``n`` and the domain file into ``out``.

    ``lengths``, when given, is asked for each problem's minimal plan length (it runs an
    optimal planner, so it is injected rather than imported here); otherwise the records
    say ``null``.
    """
    _check_count(count)
    domain.check_identity(n, seed, count - 1)  # refuse bad input before creating a folder
    out.mkdir(parents=True, exist_ok=True)
    _write_text(out / "domain.pddl", domain.domain_pddl)
    names: list[str] = []
    found: list[int | None] = []
    for index in range(count):  # one problem in memory at a time
        problem = domain.generate(n, seed, index)
        length = lengths(domain, problem) if lengths is not None else None
        names.append(problem.name)
        found.append(length)
        _write_text(out / f"{problem.name}.pddl", problem.problem_pddl)
        _write_text(out / f"{problem.name}.json", _json(problem.to_record(length)))
    return ProblemSet(domain.name, n, out, tuple(names), tuple(found))


def write_sweep(
    out: Path,
    count: int = PAPER_COUNT,
    seed: int = 0,
    domains: Sequence[BenchmarkDomain] | None = None,
    lengths: LengthFn | None = None,
) -> tuple[ProblemSet, ...]:
    """Write the paper sweep (each domain's ``sweep_ns``, ``count`` problems each) under ``out``."""
    chosen = tuple(domains) if domains is not None else paper_domains()
    sets = tuple(
        write_set(d, n, count, out / d.name / f"n{n:02d}", seed, lengths)
        for d in chosen
        for n in d.sweep_ns
    )
    _write_text(out / "manifest.json", _json(_manifest(out, count, seed, sets)))
    return sets


def _manifest(out: Path, count: int, seed: int, sets: Iterable[ProblemSet]) -> dict[str, Any]:
    return {
        "count": count,
        "seed": seed,
        "sets": [
            {
                "domain": s.domain,
                "n": s.n,
                "directory": s.directory.relative_to(out).as_posix(),
                "domain_file": "domain.pddl",
                "problems": list(s.names),
            }
            for s in sets
        ],
    }


def _json(data: dict[str, Any]) -> str:
    return json.dumps(data, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def _write_text(path: Path, text: str) -> None:
    with path.open("w", encoding="utf-8", newline="\n") as f:
        f.write(text)
