"""Per-stage accounting of model calls."""

from __future__ import annotations

import pytest

from llm.llm_stub import CountingModel
from nsplan.errors import ConfigError, LLMConnectionError
from nsplan.llm import CachedModel, LLMCache, LLMRequest, StageUsage, UsageLedger


def test_metered_models_book_calls_per_stage() -> None:
    """Each wrapper books its calls, samples and tokens to its own stage."""
    ledger = UsageLedger()
    inner = CountingModel()
    decompose = ledger.meter(inner, "decomposition")
    sample = ledger.meter(inner, "plan_sampling")
    decompose.complete(LLMRequest(prompt="goal"))
    sample.complete(LLMRequest(prompt="plan", n=4))
    sample.complete(LLMRequest(prompt="plan 2", n=2))
    d, s = ledger.stage("decomposition"), ledger.stage("plan_sampling")
    assert (d.calls, d.samples, d.prompt_tokens, d.completion_tokens) == (1, 1, 4, 2)
    assert (s.calls, s.samples, s.completion_tokens) == (2, 6, 12)
    assert s.wall_time_s == pytest.approx(0.06)
    total = ledger.total()
    assert (total.calls, total.samples) == (3, 7)
    assert list(ledger.stages()) == ["decomposition", "plan_sampling"]
    record = ledger.to_record()
    assert record["total"]["calls"] == 3 and record["stages"]["decomposition"]["samples"] == 1
    assert ledger.stage("unused") == StageUsage()


def test_cache_hits_cost_nothing_but_are_counted(tmp_cache: str) -> None:
    """Cached samples count as cached_samples and add no tokens."""
    ledger = UsageLedger()
    model = ledger.meter(CachedModel(CountingModel(), LLMCache(tmp_cache)), "formulation")
    model.complete(LLMRequest(prompt="x", n=2))
    model.complete(LLMRequest(prompt="x", n=2))
    usage = ledger.stage("formulation")
    assert (usage.calls, usage.samples, usage.cached_samples) == (2, 4, 2)
    assert usage.completion_tokens == 4


def test_failed_calls_are_not_booked() -> None:
    """A call that raises books nothing."""
    ledger = UsageLedger()
    model = ledger.meter(CountingModel(fail_with=LLMConnectionError("down")), "s")
    with pytest.raises(LLMConnectionError):
        model.complete(LLMRequest(prompt="x"))
    assert ledger.stage("s").calls == 0
    with pytest.raises(ConfigError):
        ledger.meter(CountingModel(), "").complete(LLMRequest(prompt="x"))
