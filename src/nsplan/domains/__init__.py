"""Benchmark domains of the paper (Blocksworld-new, Gripper-new, Barman-new) and their IPC forms.

Each domain carries its PDDL text and a generator of reproducible, solvable problems with
natural-language scene and goal texts::

    from nsplan.domains import get_domain, write_sweep

    problem = get_domain("blocksworld-new").generate(n=5, seed=0, index=3)
    problem.problem_pddl, problem.scene_text, problem.goal_text
    write_sweep(Path("sweep"))   # the paper's sweep: 30 problems per domain and size

Minimal plan lengths need an optimal planner: see ``nsplan.domains.optimal``.
"""

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.identity import identify
from nsplan.domains.registry import DOMAINS, domain_names, get_domain, paper_domains
from nsplan.domains.render import Atom, render_problem
from nsplan.domains.sweep import (
    PAPER_COUNT,
    LengthFn,
    ProblemSet,
    generate_set,
    write_set,
    write_sweep,
)

__all__ = [
    "DOMAINS",
    "PAPER_COUNT",
    "Atom",
    "BenchmarkDomain",
    "GeneratedProblem",
    "LengthFn",
    "ProblemSet",
    "ProblemSpec",
    "domain_names",
    "generate_set",
    "get_domain",
    "identify",
    "paper_domains",
    "render_problem",
    "write_set",
    "write_sweep",
]
