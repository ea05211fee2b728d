"""Say which benchmark domain a parsed domain is: one answer for every stage that asks.

The stages with per-domain knowledge (shipped formulation, decomposition and CoT examples,
robot translators, simulated scenes) all ask ``identify``, so an edited copy of a benchmark
domain is either recognised by all of them or by none. A domain is recognised by its
structure, as parsed: requirements, types, predicates, constants, functions, derived rules
and action schemas (parameters, preconditions, effects) must equal a registered domain's.
Formatting, comments, the order of declarations and the domain's own name do not count, so a
reformatted or renamed copy is still the benchmark domain, and a copy with one action
changed is not (its shipped examples may no longer be valid plans of it). Nor do an action's
variable names or the order of its conjuncts: PlanBench's Blocksworld writes IPC's
``pick-up`` with ``?ob`` for ``?x`` and its effects in another order, and it is IPC's domain.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from nsplan.model.domain import Domain
from nsplan.model.schema import ActionSchema, AtomTemplate

__all__ = ["identify"]


def identify(domain: Domain) -> str | None:
    """Return the registry name of the benchmark domain ``domain`` is, or None.

    Two benchmarks with the same structure (Barman-new keeps IPC Barman's actions; its
    problems differ) are told apart by the domain's own name; failing that the first
    registered wins. Memoised on the domain: every stage of a run asks about the same one.
    """
    return domain.remember("benchmark-identity", lambda: _match(domain))


def _structure(domain: Domain) -> tuple[Any, ...]:
    """Return what identifies a domain: what it says, without its name, text or requirements."""
    return (
        dict(domain.types),
        dict(domain.type_parents),
        dict(domain.predicates),
        dict(domain.constants),
        dict(domain.functions),
        {name: _schema_shape(schema) for name, schema in domain.schemas.items()},
        domain.axioms,
    )


def _schema_shape(schema: ActionSchema) -> Any:
    """Return a schema up to its variables' names and the order of its conjuncts.

    Variables are renamed by position (``?0``, ``?1``, ...) and the conjunct lists become
    sets. A schema with conditional or quantified effects or a non-conjunctive precondition
    is compared as written (its variables reach into nested formulas).
    """
    if schema.effects or schema.condition is not None:
        return schema
    names = {p.name: f"?{i}" for i, p in enumerate(schema.params)}

    def atoms(templates: tuple[AtomTemplate, ...]) -> frozenset[tuple[str, tuple[str, ...]]]:
        return frozenset((a.predicate, tuple(names.get(t, t) for t in a.terms)) for a in templates)

    def pairs(constraints: tuple[tuple[str, str], ...]) -> frozenset[frozenset[str]]:
        return frozenset(frozenset(names.get(t, t) for t in pair) for pair in constraints)

    return (
        tuple(p.types for p in schema.params),
        atoms(schema.pre_pos),
        atoms(schema.pre_neg),
        pairs(schema.equal),
        pairs(schema.distinct),
        atoms(schema.add),
        atoms(schema.delete),
        schema.cost,
        atoms(schema.cost_terms),
    )


def _match(domain: Domain) -> str | None:
    structure = _structure(domain)
    matches = [(name, pddl_name) for name, pddl_name, shape in _registered() if shape == structure]
    named = [name for name, pddl_name in matches if pddl_name == domain.name.lower()]
    first = named or [name for name, _ in matches]
    return first[0] if first else None


@cache
def _registered() -> tuple[tuple[str, str, tuple[Any, ...]], ...]:
    """Parse each registered domain once per process (their texts are package constants):
    its registry name, its PDDL name and its structure."""
    from nsplan.domains.registry import DOMAINS
    from nsplan.pddl import parse_domain

    parsed = (
        (name, parse_domain(text))
        for name, d in DOMAINS.items()
        for text in (d.domain_pddl, *d.variant_pddl)
    )
    return tuple((name, domain.name.lower(), _structure(domain)) for name, domain in parsed)
