"""How many distinct problems a sweep plans: problems are compared by content, not by seed.

A generator's small sizes repeat themselves (Blocksworld-new at n = 2 has two problems in
all), so "30 problems per size" can be far fewer different ones. The sweep says so before it
starts and writes the counts into RUNDIR/run.json; each record carries its ``problem_hash``
(``nsplan.model.problem_hash``: init and goal, object names as written) for the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from nsplan.bench.config import BenchConfig

__all__ = ["DistinctCount", "distinct_problems"]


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


def distinct_problems(config: BenchConfig) -> tuple[DistinctCount, ...]:
    """Generate every problem of the sweep once and count the distinct ones per size."""
    from nsplan.domains import get_domain
    from nsplan.model import problem_hash
    from nsplan.pddl import parse_domain, parse_problem

    counts: list[DistinctCount] = []
    for name in config.domains:
        domain = get_domain(name)
        parsed = parse_domain(domain.domain_pddl)
        for n in config.sizes(name):
            hashes = {
                problem_hash(parse_problem(parsed, domain.generate(n, config.seed, i).problem_pddl))
                for i in range(config.problems)
            }
            counts.append(DistinctCount(name, n, config.problems, len(hashes)))
    return tuple(counts)
