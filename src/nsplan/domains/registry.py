"""The explicit registry of benchmark domains: a literal dict from name to domain."""

from __future__ import annotations

from nsplan.domains import barman, barman_new, blocksworld, blocksworld_new, gripper, gripper_new
from nsplan.domains.base import BenchmarkDomain
from nsplan.errors import ConfigError

#: Every benchmark domain nsplan ships, by the name the CLI and the records use.
DOMAINS: dict[str, BenchmarkDomain] = {
    "blocksworld-new": blocksworld_new.DOMAIN,
    "gripper-new": gripper_new.DOMAIN,
    "barman-new": barman_new.DOMAIN,
    "blocksworld": blocksworld.DOMAIN,
    "gripper": gripper.DOMAIN,
    "barman": barman.DOMAIN,
}


def get_domain(name: str) -> BenchmarkDomain:
    """Look a domain up by name; an unknown name raises ``ConfigError`` listing the known ones."""
    try:
        return DOMAINS[name]
    except KeyError:
        known = ", ".join(DOMAINS)
        raise ConfigError(f"unknown benchmark domain {name!r}; known: {known}") from None


def domain_names() -> tuple[str, ...]:
    """Name every registered domain, paper domains first."""
    return tuple(DOMAINS)


def paper_domains() -> tuple[BenchmarkDomain, ...]:
    """Return the domains of the paper's experiment sweep, in registry order."""
    return tuple(d for d in DOMAINS.values() if d.in_paper_sweep)
