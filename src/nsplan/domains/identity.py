"""Say which benchmark domain a parsed domain is: one answer for every stage that asks.

The stages with per-domain knowledge (shipped formulation, decomposition and CoT examples,
robot translators, simulated scenes) all ask ``identify``, so an edited copy of a benchmark
domain is either recognised by all of them or by none. A domain is recognised by its
structure, as parsed: requirements, types, predicates, constants, functions, derived rules
and action schemas (parameters, preconditions, effects) must equal a registered domain's.
Formatting, comments, the order of declarations and the domain's own name do not count, so a
reformatted or renamed copy is still the benchmark domain, and a copy with one action
changed is not (its shipped examples may no longer be valid plans of it).
"""

from __future__ import annotations

from functools import cache
from typing import Any

from nsplan.model.domain import Domain

__all__ = ["identify"]


def identify(domain: Domain) -> str | None:
    """Return the registry name of the benchmark domain ``domain`` is, or None.

    Memoised on the domain: every stage of a run asks about the same parsed domain.
    """
    return domain.remember("benchmark-identity", lambda: _match(_structure(domain)))


def _structure(domain: Domain) -> tuple[Any, ...]:
    """Return what identifies a domain: what it says, without its name, text or requirements."""
    return (
        dict(domain.types),
        dict(domain.type_parents),
        dict(domain.predicates),
        dict(domain.constants),
        dict(domain.functions),
        dict(domain.schemas),
        domain.axioms,
    )


def _match(structure: tuple[Any, ...]) -> str | None:
    for name, registered in _registered():
        if registered == structure:
            return name
    return None


@cache
def _registered() -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """Parse each registered domain once per process (their texts are package constants)."""
    from nsplan.domains.registry import DOMAINS
    from nsplan.pddl import parse_domain

    return tuple(
        (name, _structure(parse_domain(text)))
        for name, d in DOMAINS.items()
        for text in (d.domain_pddl, *d.variant_pddl)
    )
