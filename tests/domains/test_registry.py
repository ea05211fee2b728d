"""The domain registry and the public surface of nsplan.domains."""

from __future__ import annotations

import pytest
from pddl.parser.domain import DomainParser

from nsplan.domains import DOMAINS, BenchmarkDomain, domain_names, get_domain, paper_domains
from nsplan.errors import ConfigError


def test_registry_holds_the_paper_domains_and_their_ipc_forms() -> None:
    """The registry names the three paper domains and the three classic IPC ones."""
    assert domain_names() == (
        "blocksworld-new",
        "gripper-new",
        "barman-new",
        "blocksworld",
        "gripper",
        "barman",
    )
    assert [d.name for d in paper_domains()] == ["blocksworld-new", "gripper-new", "barman-new"]
    for name, d in DOMAINS.items():
        assert d.name == name


def test_unknown_domain_is_a_config_error_naming_the_known_ones() -> None:
    """A typo in a domain name is bad input (exit code 2), and the message helps fix it."""
    with pytest.raises(ConfigError, match="blocksworld-new"):
        get_domain("blocksworld-neww")


def test_paper_sweep_sizes() -> None:
    """The paper sweeps n = 2..10, Blocksworld-new from n = 3."""
    assert get_domain("blocksworld-new").sweep_ns == tuple(range(3, 11))
    assert get_domain("gripper-new").sweep_ns == tuple(range(2, 11))
    assert get_domain("barman-new").sweep_ns == tuple(range(2, 11))


def test_domain_text_parses_and_names_the_declared_domain(domain: BenchmarkDomain) -> None:
    """Each domain text parses with the pddl library and declares the domain its problems use."""
    parsed = DomainParser()(domain.domain_pddl)
    assert str(parsed.name) == domain.pddl_domain_name


def test_new_domains_use_the_readable_predicates() -> None:
    """Blocksworld-new names positions: on-table takes one, and clear-table exists."""
    text = get_domain("blocksworld-new").domain_pddl
    for needle in (
        "(on ?b1 - block ?b2 - block)",
        "(on-table ?b - block ?p - position)",
        "(clear ?b - block)",
        "(clear-table ?p - position)",
        "(hand-empty)",
        "(holding ?b - block)",
        ":requirements :strips :typing)",
    ):
        assert needle in text
