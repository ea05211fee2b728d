"""One-shot formulation examples: shipped package data for the benchmarks, built for others.

A formulation example is a scene and a goal with the problem PDDL that encodes them. The
benchmark domains ship one each (``examples/<domain>/formulation.json``), made from a small
generated problem and checked by a test against the generator and the domain. A user's own
domain gets a *synthetic* example (``synthetic_example``): objects named after their types,
a few well-typed facts and a goal, with the scene written as a plain list of those facts.
It teaches the answer format and the domain's vocabulary, not the meaning of the domain.
"""

from __future__ import annotations

import itertools
import json
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError, NsplanError
from nsplan.model.domain import Domain
from nsplan.prompts import example_text

__all__ = [
    "FormulationExample",
    "formulation_example",
    "synthetic_example",
]


@dataclass(frozen=True, slots=True)
class FormulationExample:
    """A one-shot example: scene and goal texts and the problem PDDL that encodes them.

    ``objects`` maps the example's object names to their types; the grammar uses it to guess
    the types of similarly named objects in a new scene. ``source`` says where it came from.
    """

    domain: str
    scene: str
    goal: str
    problem_pddl: str
    objects: tuple[tuple[str, str], ...] = ()
    source: str = ""

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (also the shipped file format)."""
        return {
            "domain": self.domain,
            "scene": self.scene,
            "goal": self.goal,
            "problem_pddl": self.problem_pddl,
            "objects": [list(p) for p in self.objects],
            "source": self.source,
        }

    @classmethod
    def from_record(cls, data: Any, source: str = "") -> FormulationExample:
        """Rebuild from ``to_record`` output; raises ConfigError if it is not that shape."""
        try:
            return cls(
                domain=str(data["domain"]),
                scene=str(data["scene"]),
                goal=str(data["goal"]),
                problem_pddl=str(data["problem_pddl"]),
                objects=tuple((str(o), str(t)) for o, t in data.get("objects", ())),
                source=str(data.get("source", source)) or source,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(
                f"not a formulation example{f' ({source})' if source else ''}: {exc}"
            ) from exc

    @classmethod
    def from_file(cls, path: str | Path) -> FormulationExample:
        """Read a user's example file (the JSON of ``to_record``)."""
        try:
            data = json.loads(Path(path).read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"cannot read formulation example {path}: {exc}") from exc
        return cls.from_record(data, str(path))


def _shipped(folder: str) -> FormulationExample | None:
    text = example_text(folder, "formulation.json")
    if text is None:
        return None
    return FormulationExample.from_record(json.loads(text), f"examples/{folder}/formulation.json")


def formulation_example(
    domain: Domain | str, rng: random.Random | None = None
) -> FormulationExample:
    """Return the shipped example of a benchmark domain, else a synthetic one.

    A benchmark domain is the one ``nsplan.domains.identify`` names (the answer every stage
    gets); its shipped example is used only if the example's problem parses against this
    domain, so an edited copy or a variant whose example does not fit gets a synthetic one.
    """
    from nsplan.domains import identify
    from nsplan.pddl import parse_domain, parse_problem

    parsed = parse_domain(domain) if isinstance(domain, str) else domain
    name = identify(parsed)
    shipped = _shipped(name) if name is not None else None
    if shipped is not None:
        try:
            parse_problem(parsed, shipped.problem_pddl)
            return shipped
        except NsplanError:
            pass
    return synthetic_example(parsed.domain_pddl, rng or random.Random(0))


def synthetic_example(domain_text: str, rng: random.Random) -> FormulationExample:
    """Build an example for any domain: typed objects, a few random facts, a one-fact goal.

    Objects are named after their types (``block1``, ``block2``), two per leaf type (at most
    eight); the initial state holds one random well-typed fact per predicate and the goal is
    one fact of an action-changed predicate that is not initially true (ConfigError if the
    domain has none). The scene lists the
    facts in words-free form ("on block1 block2 holds"), so it cannot mislead about meaning.
    """
    from nsplan.grammars.problem import domain_signature
    from nsplan.pddl import parse_domain, parse_problem

    domain = parse_domain(domain_text)
    sig = domain_signature(domain)
    parents = {p for _, p in sig.types if p is not None}
    leaves = [t for t, _ in sig.types if t not in parents] or ["object"]
    objects: list[tuple[str, str]] = []
    for typ in leaves[:4]:
        stem = re.sub(r"[^a-z]", "", typ) or "obj"
        objects += [(f"{stem}{i}", typ) for i in (1, 2)]
    consts = list(sig.constants)

    def fits(typ: str) -> list[str]:
        sub = sig.subtypes(typ)
        return [o for o, t in objects + consts if t in sub or not sig.typed]

    static = domain.static_predicates
    init: list[str] = []
    others: list[str] = []
    for pred, params in sig.predicates:
        choices = [sorted({o for t in ts for o in fits(t)}) for ts in params]
        if any(not c for c in choices):
            continue
        atoms = [
            f"({pred}{''.join(' ' + a for a in args)})"
            for args in itertools.islice(itertools.product(*choices), 64)
        ]
        pick = rng.choice(atoms)
        init.append(pick)
        if pred not in static:
            others += [a for a in atoms if a != pick]
    init = sorted(set(init))
    fluent = sorted(set(others) - set(init))
    if not fluent:
        raise ConfigError(f"cannot build a formulation example for {sig.name}: no goal fact")
    goal = [rng.choice(fluent)]
    name = "example"
    if sig.typed:
        decl = "\n".join(
            f"    {' '.join(o for o, t in objects if t == typ)} - {typ}"
            for typ in dict.fromkeys(t for _, t in objects)
        )
    else:
        decl = "    " + " ".join(o for o, _ in objects)
    problem = (
        f"(define (problem {name})\n  (:domain {sig.name})\n  (:objects\n{decl})\n"
        f"  (:init\n{''.join(f'    {f}{chr(10)}' for f in init).rstrip()})\n"
        f"  (:goal (and\n{''.join(f'    {f}{chr(10)}' for f in goal).rstrip()}))\n)"
    )
    try:
        problem = parse_problem(domain, problem).problem_pddl()  # the grammar's layout
    except NsplanError as exc:  # pragma: no cover - the construction is checked by tests
        raise ConfigError(f"cannot build a formulation example for {sig.name}: {exc}") from exc
    names = ", ".join(f"{o} ({t})" for o, t in objects)
    scene = f"The objects are {names}. These facts hold: " + "; ".join(f[1:-1] for f in init) + "."
    goal_text = "Make these facts hold: " + "; ".join(f[1:-1] for f in goal) + "."
    return FormulationExample(
        domain=sig.name,
        scene=scene,
        goal=goal_text,
        problem_pddl=problem,
        objects=tuple(objects),
        source="synthetic",
    )
