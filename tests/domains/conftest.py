"""Fixtures for the benchmark-domain tests: every domain, and a sample of the sweep."""

from __future__ import annotations

import pytest

from domains.sampling import sample_id, sweep_sample
from nsplan.domains import DOMAINS, BenchmarkDomain, GeneratedProblem


@pytest.fixture(params=list(DOMAINS), ids=list(DOMAINS))
def domain(request: pytest.FixtureRequest) -> BenchmarkDomain:
    """Parametrise a test over every registered domain."""
    return DOMAINS[request.param]


@pytest.fixture(params=sweep_sample(), ids=sample_id)
def sampled(request: pytest.FixtureRequest) -> tuple[BenchmarkDomain, GeneratedProblem]:
    """Parametrise a test over one problem per domain and sweep size (seed 0)."""
    name, n, index = request.param
    d = DOMAINS[name]
    return d, d.generate(n, 0, index)
