"""What a benchmark domain is: its PDDL text, its sweep range and a seeded problem generator.

A domain module supplies two plain functions, ``build(n, rng) -> ProblemSpec`` (objects,
initial facts, goal facts and the two natural-language texts) and ``witness(problem)`` (a
valid plan built by construction). ``BenchmarkDomain`` wraps them with what every domain
shares: the random generator derived from ``(domain, n, seed, index)``, the stable problem
name and the PDDL rendering. Keeping the shared part here means no domain can forget to be
reproducible, and a generated problem's solvability is certified by its witness plan, not
by hoping a planner finds one.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any, TypeAlias

from nsplan.domains.render import Atom, render_problem
from nsplan.errors import ConfigError

#: The untyped type name; objects of this type are written without ``- type``.
UNTYPED = "object"


@dataclass(frozen=True, slots=True)
class ProblemSpec:
    """The content of one problem before it gets a name: facts plus their descriptions.

    ``objects`` keeps declaration order as ``(name, type)`` pairs; ``init`` and ``goal`` keep
    the order in which the builder produced them, which is deterministic (builders never
    iterate over sets), and is the order of the PDDL text.
    """

    objects: tuple[tuple[str, str], ...]
    init: tuple[Atom, ...]
    goal: tuple[Atom, ...]
    scene_text: str
    goal_text: str


@dataclass(frozen=True, slots=True)
class GeneratedProblem:
    """One generated benchmark problem: its identity, its PDDL and its natural-language texts."""

    name: str
    domain: str
    n: int
    seed: int
    index: int
    objects: tuple[tuple[str, str], ...]
    init: tuple[Atom, ...]
    goal: tuple[Atom, ...]
    problem_pddl: str
    scene_text: str
    goal_text: str

    def objects_of_type(self, type_name: str) -> tuple[str, ...]:
        """Name the objects declared with exactly ``type_name``, in declaration order."""
        return tuple(name for name, typ in self.objects if typ == type_name)

    def to_record(self, minimal_plan_length: int | None = None) -> dict[str, Any]:
        """Describe the problem as the JSON record written beside its PDDL file.

        ``minimal_plan_length`` is only known when an optimal planner solved the problem,
        so it is passed in by whoever ran that planner and is ``None`` otherwise.
        """
        counts: dict[str, int] = {}
        for _, typ in self.objects:
            counts[typ] = counts.get(typ, 0) + 1
        return {
            "name": self.name,
            "domain": self.domain,
            "n": self.n,
            "seed": self.seed,
            "index": self.index,
            "problem_file": f"{self.name}.pddl",
            "object_counts": dict(sorted(counts.items())),
            "scene": self.scene_text,
            "goal": self.goal_text,
            "minimal_plan_length": minimal_plan_length,
        }


BuildFn: TypeAlias = Callable[[int, random.Random], ProblemSpec]
WitnessFn: TypeAlias = Callable[[GeneratedProblem], tuple[str, ...]]


#: The largest problem size any generator accepts. A size is a count of blocks, balls or
#: cocktails, and generation is linear in it: 100,000 gives a 5-22 MB problem in a few
#: seconds (large enough for the PDDL loading benchmarks); beyond it memory grows without use.
MAX_N = 100_000

#: The largest seed or index: it appears in file names, which must stay short.
MAX_SEED = 2**63 - 1


@dataclass(frozen=True, slots=True)
class BenchmarkDomain:
    """A benchmark domain with a generator of reproducible, solvable problems.

    ``sweep_ns`` are the sizes of the paper's experiment (for the classic IPC domains: the
    sizes of their ``-new`` counterpart, for comparison); ``in_paper_sweep`` says whether
    ``--sweep`` writes this domain. ``min_n`` is the smallest size the generator accepts, and
    ``MAX_N`` the largest (for every domain). ``optimal_max_n`` is the largest size for which
    an optimal planner is worth trying by default, because optimal planning blows up quickly
    in all of these domains. ``variant_files`` are other forms of the same benchmark that
    ``nsplan.domains.identify`` recognises as it (the untyped IPC-2000 blocksworld).
    """

    name: str
    title: str
    description: str
    pddl_file: str
    pddl_domain_name: str
    min_n: int
    sweep_ns: tuple[int, ...]
    in_paper_sweep: bool
    optimal_max_n: int
    build: BuildFn
    witness: WitnessFn
    #: Other PDDL forms of the same benchmark (package data), e.g. the untyped IPC-2000 text.
    variant_files: tuple[str, ...] = ()

    @property
    def domain_pddl(self) -> str:
        """Return the domain PDDL text, read from the package data next to the modules."""
        return resources.files("nsplan.domains").joinpath(self.pddl_file).read_text("utf-8")

    @property
    def variant_pddl(self) -> tuple[str, ...]:
        """Return the texts of the benchmark's other PDDL forms (``identify`` knows them too)."""
        data = resources.files("nsplan.domains")
        return tuple(data.joinpath(f).read_text("utf-8") for f in self.variant_files)

    def problem_name(self, n: int, seed: int, index: int) -> str:
        """Name a problem stably, e.g. ``blocksworld-new-n05-s0-i003``."""
        return f"{self.name}-n{n:02d}-s{seed}-i{index:03d}"

    def rng(self, n: int, seed: int, index: int) -> random.Random:
        """Derive the random generator of one problem from its identity.

        A string seed is hashed with SHA-512 by ``random.Random`` (independent of
        ``PYTHONHASHSEED``), so problem ``index`` does not depend on how many problems were
        generated before it, and the same identity gives the same problem on every machine.
        """
        return random.Random(f"nsplan/{self.name}/n{n}/s{seed}/i{index}")

    def generate(self, n: int, seed: int = 0, index: int = 0) -> GeneratedProblem:
        """Generate problem ``index`` of size ``n`` for ``seed``; same inputs, same problem."""
        self.check_identity(n, seed, index)
        spec = self.build(n, self.rng(n, seed, index))
        name = self.problem_name(n, seed, index)
        return GeneratedProblem(
            name=name,
            domain=self.name,
            n=n,
            seed=seed,
            index=index,
            objects=spec.objects,
            init=spec.init,
            goal=spec.goal,
            problem_pddl=render_problem(
                name, self.pddl_domain_name, spec.objects, spec.init, spec.goal, UNTYPED
            ),
            scene_text=spec.scene_text,
            goal_text=spec.goal_text,
        )

    def check_identity(self, n: int, seed: int = 0, index: int = 0) -> None:
        """Raise ``ConfigError`` unless ``generate(n, seed, index)`` would accept its inputs.

        Cheap, so callers can refuse a bad size before creating folders or files.
        """
        if n < self.min_n:
            raise ConfigError(f"{self.name}: n must be at least {self.min_n}, got {n}")
        if n > MAX_N:
            raise ConfigError(f"{self.name}: n must be at most {MAX_N}, got {n}")
        for what, value in (("seed", seed), ("index", index)):
            if not 0 <= value <= MAX_SEED:
                raise ConfigError(f"{self.name}: {what} must be in 0..{MAX_SEED}, got {value}")

    def witness_plan(self, problem: GeneratedProblem) -> tuple[str, ...]:
        """Return a valid plan for ``problem`` built by construction, one ``(action ...)`` a step.

        It certifies solvability; it is not short (no attempt at optimality).
        """
        if problem.domain != self.name:
            raise ConfigError(
                f"problem {problem.name} belongs to {problem.domain}, not {self.name}"
            )
        return self.witness(problem)
