"""What a sweep runs: domains, sizes, problems per size, methods, model and limits.

A sweep is the paper's experiment (Fig. 3) for any model: every (domain, n, problem index,
method) is one *work item*. Problems come from the seeded generators of ``nsplan.domains``,
so two runs of the same command plan the same problems. The configuration splits in two:

* the *item set* (domains, sizes, problem count, methods), which may grow between runs of
  one run directory (a superset resumes and extends), and
* the *item configuration* (model spec, seed, limits), which shapes every record: a record
  is only comparable with records of the same item configuration, so a run directory refuses
  a command whose item configuration differs (``config_hash`` is part of every record).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nsplan.bench.methods import parse_methods
from nsplan.bench.suites import ProblemSuite, SuiteProblem, parse_suite
from nsplan.domains import domain_names, get_domain, paper_domains
from nsplan.errors import ConfigError
from nsplan.pipeline.methods import PAPER_SYMBOLIC
from nsplan.pipeline.spec import ResolvedMethod

__all__ = ["PRESETS", "BenchConfig", "WorkItem", "parse_n_range"]

#: The paper's sweep: its three domains at their sizes, 30 problems each, and its methods in
#: the paper's configuration: CoT with its worked examples; Fast Downward seq-opt-fdss-1;
#: the Symbolic LLM planner with Fast Downward per subgoal (``PAPER_SYMBOLIC``); the MCTS LLM
#: planner with n_s = 3, 4, 5 and without decomposition with n_s = 5, each with the
#: registry's defaults, which are the paper's (no fallback, no re-sampling, temperature 0,
#: no re-split).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "domains": tuple(d.name for d in paper_domains()),
        "ns": None,  # each domain's own sweep sizes (Blocksworld-new from n = 3)
        "problems": 30,
        "methods": (f"cot,fd,{PAPER_SYMBOLIC},mcts:ns=3,mcts:ns=4,mcts:ns=5,mcts-nodecomp:ns=5"),
    },
}

#: Largest n a sweep accepts; the generators have no bound, a sweep must.
MAX_N = 200
MAX_PROBLEMS = 10_000


def parse_n_range(text: str, option: str = "--n") -> tuple[int, ...]:
    """Parse ``2..10``, ``3,5,7`` or ``4`` (ranges and lists may mix: ``2..4,8``).

    ``option`` names the command-line option in the error messages.
    """
    ns: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)\s*(?:\.\.|-)\s*(\d+)", part)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            if lo > hi:
                raise ConfigError(f"bad {option} range {part!r}: {lo} > {hi}")
            ns.update(range(lo, hi + 1))
        elif part.isdigit():
            ns.add(int(part))
        else:
            raise ConfigError(f"bad {option} value {part!r}: use e.g. 2..10, 3,5,7 or 4")
    if not ns or min(ns) < 1 or max(ns) > MAX_N:
        raise ConfigError(f"{option} values must lie in 1..{MAX_N}, got {text!r}")
    return tuple(sorted(ns))


@dataclass(frozen=True, slots=True)
class WorkItem:
    """One planning run: a generated problem and a method, under the item configuration.

    The method is resolved once, when the sweep is configured, and travels to the worker
    as its record; ``llm`` is the model spec with defaults and environment applied, and
    ``llm_adapter`` the identity of the LoRA adapter it loads, hashed once per sweep.
    """

    domain: str
    n: int
    index: int
    method: ResolvedMethod
    seed: int
    llm: str | None
    time_limit_s: float | None
    memory_mb: int | None
    cache: str | None
    cache_mode: str
    config_hash: str
    llm_adapter: str | None = None
    #: A problem read from a suite's file (``--suite``): its path and the domain and problem
    #: texts, carried so that a worker needs no copy of the folder. None: generated.
    problem_file: str | None = None
    domain_pddl: str | None = None
    problem_pddl: str | None = None

    @property
    def key(self) -> str:
        """Return the record key: stable, readable, unique within a run directory."""
        return f"{self.domain}/n{self.n:02d}/i{self.index:03d}/{self.method.label}"

    def to_record(self) -> dict[str, Any]:
        """Return the JSON form sent to a worker process."""
        return {
            "domain": self.domain,
            "n": self.n,
            "index": self.index,
            "method": self.method.label,
            "method_record": self.method.to_record(),
            "seed": self.seed,
            "llm": self.llm,
            "time_limit_s": self.time_limit_s,
            "memory_mb": self.memory_mb,
            "cache": self.cache,
            "cache_mode": self.cache_mode,
            "config_hash": self.config_hash,
            "llm_adapter": self.llm_adapter,
            "problem_file": self.problem_file,
            "domain_pddl": self.domain_pddl,
            "problem_pddl": self.problem_pddl,
        }

    @classmethod
    def from_record(cls, data: dict[str, Any]) -> WorkItem:
        """Rebuild an item from ``to_record`` output."""
        return cls(
            domain=str(data["domain"]),
            n=int(data["n"]),
            index=int(data["index"]),
            method=ResolvedMethod.from_record(data["method_record"]),
            seed=int(data["seed"]),
            llm=data["llm"],
            time_limit_s=data["time_limit_s"],
            memory_mb=data["memory_mb"],
            cache=data["cache"],
            cache_mode=str(data["cache_mode"]),
            config_hash=str(data["config_hash"]),
            llm_adapter=data.get("llm_adapter"),
            problem_file=data.get("problem_file"),
            domain_pddl=data.get("domain_pddl"),
            problem_pddl=data.get("problem_pddl"),
        )


@dataclass(frozen=True, slots=True)
class BenchConfig:
    """A whole sweep; ``ns`` None means each domain's own sweep sizes."""

    domains: tuple[str, ...]
    ns: tuple[int, ...] | None
    problems: int
    methods: tuple[ResolvedMethod, ...]
    llm: str | None = None
    seed: int = 0
    time_limit_s: float | None = 120.0
    memory_mb: int | None = 4096
    cache: str | None = None
    cache_mode: str = "rw"
    #: The problems read from files (``--suite``) instead of generated; ``domains`` is then
    #: the suite's label alone, ``ns`` filters its sizes and ``problems`` caps each size.
    suite: ProblemSuite | None = None
    #: The model spec the model methods run (see ``model_spec``), fixed when the config is
    #: made, so that a later change of ``$NSPLAN_LLM`` cannot change what it says.
    resolved_llm: str = field(init=False, default="")
    #: The identity of the LoRA adapter ``resolved_llm`` loads (its file hashed once, here).
    llm_adapter: str | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        known = domain_names() if self.suite is None else (self.suite.label,)
        for name in self.domains:
            if name not in known:
                raise ConfigError(f"unknown domain {name!r}; known: {', '.join(known)}")
        if not self.domains:
            raise ConfigError("a sweep needs at least one domain")
        if not self.methods:
            raise ConfigError("a sweep needs at least one method")
        if not 1 <= self.problems <= MAX_PROBLEMS:
            raise ConfigError(f"--problems must lie in 1..{MAX_PROBLEMS}, got {self.problems}")
        if self.time_limit_s is not None and not (
            math.isfinite(self.time_limit_s) and 0 < self.time_limit_s <= 86_400
        ):
            raise ConfigError(f"--time-limit must lie in (0, 86400] s, got {self.time_limit_s}")
        if self.memory_mb is not None and not 64 <= self.memory_mb <= 1_048_576:
            raise ConfigError(f"--memory-limit must lie in 64..1048576 MB, got {self.memory_mb}")
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        if self.cache_mode not in ("rw", "replay", "off"):
            raise ConfigError(f"--cache-mode must be rw, replay or off, not {self.cache_mode!r}")
        if self.suite is not None and not any(self.sizes(d) for d in self.domains):
            raise ConfigError(
                f"the sweep has no runs: {self.suite.label} has sizes (objects) "
                f"{', '.join(map(str, self.suite.sizes()))}, not --n {self._asked_ns()}"
            )
        if not any(self.sizes(d) for d in self.domains):
            smallest = ", ".join(f"{d} from {get_domain(d).min_n}" for d in self.domains)
            raise ConfigError(
                f"the sweep has no runs: no domain takes the sizes --n {self._asked_ns()} "
                f"({smallest})"
            )
        from nsplan.llm.spec import adapter_identity

        object.__setattr__(self, "resolved_llm", self._resolve_llm())
        object.__setattr__(self, "llm_adapter", adapter_identity(self.resolved_llm))

    def _asked_ns(self) -> str:
        return ",".join(str(n) for n in self.ns or ())

    def check_cache(self) -> None:
        """Raise ConfigError, before any run, for a ``--cache`` file the runs cannot use.

        Each run opens the cache in its own worker; a folder or a file that is not a cache
        would otherwise fail every run, one record at a time.
        """
        if self.cache is None or self.cache_mode == "off":
            return
        from nsplan.errors import CacheError
        from nsplan.llm import LLMCache

        path = Path(self.cache).expanduser()
        if path.is_dir():
            raise ConfigError(f"--cache {path}: is a folder; give the cache file")
        if not path.exists():
            if self.cache_mode == "replay":
                raise ConfigError(f"--cache {path}: no such file (replay reads an existing one)")
            if not path.parent.is_dir():
                raise ConfigError(f"--cache {path}: the folder {path.parent} does not exist")
            return
        try:
            LLMCache(path, readonly=True).close()
        except CacheError as exc:
            raise ConfigError(f"--cache {path}: {exc}") from exc

    @classmethod
    def build(
        cls,
        *,
        domains: str | None,
        ns: str | None,
        problems: int | None,
        methods: str | None,
        preset: str | None = None,
        suite: str | None = None,
        **rest: Any,
    ) -> BenchConfig:
        """Build from command-line strings; a preset fills what is not given.

        With ``suite`` (``planbench:DIR``) the problems are that folder's, every one of them
        unless ``problems`` caps each size; a preset then gives only its methods.
        """
        base: dict[str, Any] = {}
        if preset is not None:
            if preset not in PRESETS:
                raise ConfigError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
            base = dict(PRESETS[preset])
        files: ProblemSuite | None = None
        if suite is not None:
            if domains is not None:
                raise ConfigError("give --domains or --suite, not both")
            files = parse_suite(suite)
            base |= {"domains": (files.label,), "ns": None, "problems": MAX_PROBLEMS}
        dom_text = domains if domains is not None else ",".join(base.get("domains", ()))
        method_text = methods if methods is not None else base.get("methods")
        if not dom_text:
            raise ConfigError("name the domains (--domains a,b) or a preset (--preset paper)")
        if not method_text:
            raise ConfigError("name the methods (--methods fd,symbolic) or a preset")
        return cls(
            domains=tuple(d.strip() for d in dom_text.split(",") if d.strip()),
            ns=parse_n_range(ns) if ns is not None else base.get("ns"),
            problems=problems if problems is not None else int(base.get("problems", 1)),
            methods=parse_methods(method_text),
            suite=files,
            **rest,
        )

    def model_spec(self) -> str | None:
        """Return the model spec the model methods run: ``--llm``, else ``$NSPLAN_LLM``, else
        ``embedded``.

        Resolved once, in the process that starts the sweep, so that every record names the
        model that ran, whatever a worker's environment says. It is part of the item
        configuration even when no method of this command asks a model, so that a run
        directory of Fast Downward runs can later be extended with the model methods.
        """
        return self.resolved_llm

    def _resolve_llm(self) -> str:
        from nsplan.llm.spec import default_spec, parse_spec

        text = self.llm or default_spec()
        return str(parse_spec(text))  # a bad spec fails here, before any work

    def item_config(self) -> dict[str, Any]:
        """Return what shapes every record (not which items exist)."""
        return {
            "llm": self.resolved_llm,
            # The LoRA adapter the model spec loads (its hash): a retrained policy is
            # another model, so its records are not mixed with the old one's.
            "llm_adapter": self.llm_adapter,
            "seed": self.seed,
            "time_limit_s": self.time_limit_s,
            "memory_mb": self.memory_mb,
        } | ({"suite": self.suite.to_record()} if self.suite is not None else {})

    @property
    def config_hash(self) -> str:
        """Hash the item configuration: records with the same hash are comparable."""
        return _config_hash(self.item_config())

    def sizes(self, domain: str) -> tuple[int, ...]:
        """Return the sizes swept for ``domain`` (those its generator accepts, or a suite's
        sizes that ``ns`` names)."""
        if self.suite is not None:
            return tuple(n for n in self.suite.sizes() if self.ns is None or n in self.ns)
        d = get_domain(domain)
        ns = self.ns if self.ns is not None else d.sweep_ns
        return tuple(n for n in ns if n >= d.min_n)

    def items(self) -> tuple[WorkItem, ...]:
        """Return every work item, in a fixed order: domain, n, problem, method."""
        config = self.item_config()
        h, adapter = _config_hash(config), config["llm_adapter"]
        uses = {m.label: m.uses_model for m in self.methods}
        return tuple(
            WorkItem(
                domain=dom,
                n=n,
                index=index,
                method=m,
                seed=self.seed,
                llm=config["llm"] if uses[m.label] else None,
                time_limit_s=self.time_limit_s,
                memory_mb=self.memory_mb,
                cache=self.cache,
                cache_mode=self.cache_mode,
                config_hash=h,
                llm_adapter=adapter if uses[m.label] else None,
                **_from_file(self.suite, file),
            )
            for dom in self.domains
            for n in self.sizes(dom)
            for index, file in self._problems(n)
            for m in self.methods
        )

    def _problems(self, n: int) -> list[tuple[int, SuiteProblem | None]]:
        """Return the problems of size ``n``: indices 0.. of the generator, or a suite's."""
        if self.suite is None:
            return [(i, None) for i in range(self.problems)]
        return [(p.index, p) for p in self.suite.at(n, self.problems)]

    def to_record(self) -> dict[str, Any]:
        """Return the JSON form written to RUNDIR/run.json."""
        return {
            "domains": list(self.domains),
            "ns": list(self.ns) if self.ns is not None else None,
            "problems": self.problems,
            "methods": [m.label for m in self.methods],
            "suite": self.suite.to_record() if self.suite is not None else None,
            **self.item_config(),
            "config_hash": self.config_hash,
        }


def _from_file(suite: ProblemSuite | None, problem: SuiteProblem | None) -> dict[str, Any]:
    """Return a suite problem's WorkItem fields (none for a generated problem)."""
    if suite is None or problem is None:
        return {}
    return {
        "problem_file": problem.path,
        "domain_pddl": suite.domain_pddl,
        "problem_pddl": problem.problem_pddl,
    }


def _config_hash(item_config: dict[str, Any]) -> str:
    text = json.dumps(item_config, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
