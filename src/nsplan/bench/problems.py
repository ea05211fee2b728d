"""How many distinct problems a sweep plans: problems are compared by content, not by seed.

A generator's small sizes repeat themselves (Blocksworld-new at n = 2 has two problems in
all), so "30 problems per size" can be far fewer different ones. The sweep says so before it
starts and writes the counts into RUNDIR/run.json; each record carries its ``problem_hash``
(``nsplan.model.problem_hash``: init and goal, object names as written) for the report.
A suite's files (``--suite``) are counted the same way: PlanBench's sets hold repeats too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from nsplan.bench.config import BenchConfig, WorkItem
    from nsplan.model import Domain

__all__ = ["DistinctCount", "distinct_problems", "generated_problem_hash", "item_texts"]


@dataclass(frozen=True, slots=True)
class DistinctCount:
    """The problems of one (domain, n): how many the sweep asks for, how many differ."""

    domain: str
    n: int
    asked: int
    distinct: int

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {"domain": self.domain, "n": self.n, "asked": self.asked, "distinct": self.distinct}

    def describe(self) -> str:
        """Say it in one line."""
        return (
            f"{self.domain} n={self.n}: {self.distinct} distinct problem"
            f"{'s' if self.distinct != 1 else ''} among the {self.asked} asked"
        )


def generated_problem_hash(
    name: str, n: int, seed: int, index: int, parsed: Domain | None = None
) -> str:
    """Generate problem ``index`` of ``(name, n, seed)`` and hash its content; ``parsed`` is
    the domain already parsed (else it is parsed here, about a millisecond)."""
    from nsplan.domains import get_domain
    from nsplan.model import problem_hash
    from nsplan.pddl import parse_domain, parse_problem

    domain = get_domain(name)
    parsed = parsed if parsed is not None else parse_domain(domain.domain_pddl)
    return problem_hash(parse_problem(parsed, domain.generate(n, seed, index).problem_pddl))


def item_texts(item: WorkItem) -> tuple[str, str]:
    """Return the domain and problem PDDL of an item: a suite's file, or generated."""
    if item.domain_pddl is not None and item.problem_pddl is not None:
        return item.domain_pddl, item.problem_pddl
    from nsplan.domains import get_domain

    domain = get_domain(item.domain)
    return domain.domain_pddl, domain.generate(item.n, item.seed, item.index).problem_pddl


def item_problem_hash(item: WorkItem) -> str:
    """Hash the item's problem (a few ms; used where the worker holds none)."""
    from nsplan.model import problem_hash
    from nsplan.pddl import parse_domain, parse_problem

    domain_pddl, problem_pddl = item_texts(item)
    return problem_hash(parse_problem(parse_domain(domain_pddl), problem_pddl))


def distinct_problems(config: BenchConfig) -> tuple[DistinctCount, ...]:
    """Generate every problem of the sweep once and count the distinct ones per size."""
    from nsplan.domains import get_domain
    from nsplan.pddl import parse_domain

    if config.suite is not None:
        suite = config.suite
        return tuple(
            DistinctCount(
                suite.label,
                n,
                len(chosen := suite.at(n, config.problems)),
                len({p.problem_hash for p in chosen}),
            )
            for n in config.sizes(suite.label)
        )
    counts: list[DistinctCount] = []
    for name in config.domains:
        parsed = parse_domain(get_domain(name).domain_pddl)
        for n in config.sizes(name):
            hashes = {
                generated_problem_hash(name, n, config.seed, i, parsed)
                for i in range(config.problems)
            }
            counts.append(DistinctCount(name, n, config.problems, len(hashes)))
    return tuple(counts)
