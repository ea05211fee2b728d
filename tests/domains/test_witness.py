"""Solvable by construction: every domain's witness plan is valid for its problems."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nsplan.domains import DOMAINS, BenchmarkDomain, GeneratedProblem, get_domain
from nsplan.errors import ConfigError
from nsplan.model import parse_plan, validate
from nsplan.pddl import parse_task


def _check(d: BenchmarkDomain, p: GeneratedProblem) -> None:
    task = parse_task(d.domain_pddl, p.problem_pddl, problem_source=p.name)
    plan = parse_plan("\n".join(d.witness_plan(p)))
    report = validate(task, plan)
    assert report.valid, f"{p.name}: {report.describe()}"


def test_witness_plan_is_valid(sampled: tuple[BenchmarkDomain, GeneratedProblem]) -> None:
    """The witness plan of a sampled sweep problem validates against its PDDL."""
    _check(*sampled)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(list(DOMAINS)),
    n=st.integers(min_value=1, max_value=14),
    seed=st.integers(min_value=0, max_value=10**6),
    index=st.integers(min_value=0, max_value=999),
)
def test_witness_plan_is_valid_for_random_identities(
    name: str, n: int, seed: int, index: int
) -> None:
    """For any size, seed and index (also outside the sweep) the witness plan is valid."""
    d = DOMAINS[name]
    _check(d, d.generate(max(n, d.min_n), seed, index))


def test_barman_witness_is_long() -> None:
    """Barman witness plans take 14 steps per cocktail: plans are long, as in the paper."""
    d = get_domain("barman-new")
    assert len(d.witness_plan(d.generate(10, 0, 0))) == 140


def test_witness_refuses_a_problem_of_another_domain() -> None:
    """Asking one domain for the witness of another domain's problem is a ConfigError."""
    p = get_domain("gripper-new").generate(3, 0, 0)
    with pytest.raises(ConfigError):
        get_domain("barman-new").witness_plan(p)
