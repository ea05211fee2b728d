"""Shared fixtures over the real PDDL fixtures in tests/data (helpers live in support.py)."""

from __future__ import annotations

import pytest

from llm_server import llama_server  # noqa: F401 - one llama.cpp server for the whole session
from support import FIXTURES


@pytest.fixture(params=FIXTURES, ids=[f"{d}-{p}" for d, p in FIXTURES])
def fixture(request: pytest.FixtureRequest) -> tuple[str, str]:
    """Parametrise a test over every fixture with a known-valid plan."""
    return request.param  # type: ignore[no-any-return]
