"""The SQLite cache: hits, misses, replay-only, partial hits, corruption, two writers at once."""

from __future__ import annotations

import json
import multiprocessing
import os
import sqlite3
import time
from pathlib import Path

import pytest

from llm.llm_stub import CountingModel, cache_writer
from nsplan.errors import CacheCorruptError, CacheMissError, ConfigError, LLMConnectionError
from nsplan.llm import (
    CachedModel,
    CacheMode,
    ChatMessage,
    LLMCache,
    LLMRequest,
    ModelIdentity,
    request_key,
    sample_key,
)


def _cached(
    path: str, mode: CacheMode = CacheMode.READ_WRITE, **kw: object
) -> tuple[CachedModel, CountingModel]:
    inner = CountingModel(**kw)  # type: ignore[arg-type]
    return CachedModel(inner, LLMCache(path), mode), inner


def test_second_identical_call_is_a_hit_without_touching_the_model(tmp_cache: str) -> None:
    """A repeated request is answered from the cache, costs no tokens, and marks samples cached."""
    model, inner = _cached(tmp_cache)
    request = LLMRequest(prompt="plan", n=3, temperature=0.7)
    first = model.complete(request)
    assert first.cached_samples == 0 and len(inner.calls) == 1
    second = model.complete(request)
    assert len(inner.calls) == 1
    assert second.cached_samples == 3
    assert all(s.cached for s in second.samples)
    assert second.texts == first.texts
    assert [s.tokens for s in second.samples] == [s.tokens for s in first.samples]
    assert second.usage.prompt_tokens == 0 and second.usage.completion_tokens == 0
    assert second.samples[0].usage == first.samples[0].usage  # the original cost is kept
    model.close()


def test_cache_persists_across_processes_and_objects(tmp_cache: str) -> None:
    """A new cache object on the same file answers what an earlier one stored."""
    model, _ = _cached(tmp_cache)
    model.complete(LLMRequest(prompt="persist"))
    model.close()
    again, inner = _cached(tmp_cache)
    assert again.complete(LLMRequest(prompt="persist")).cached_samples == 1
    assert inner.calls == []


def test_more_samples_later_only_generates_the_new_ones(tmp_cache: str) -> None:
    """Asking for 5 samples after 3 asks the model for samples 3 and 4 only."""
    model, inner = _cached(tmp_cache)
    model.complete(LLMRequest(prompt="p", n=3))
    done = model.complete(LLMRequest(prompt="p", n=5))
    assert [(r.first_sample, r.n) for r in inner.calls] == [(0, 3), (3, 2)]
    assert done.cached_samples == 3
    assert [s.index for s in done.samples] == [0, 1, 2, 3, 4]
    assert [s.cached for s in done.samples] == [True, True, True, False, False]


def test_different_requests_and_models_do_not_collide(tmp_cache: str) -> None:
    """Temperature, prompt, chat-vs-raw and model identity are all part of the key."""
    model, inner = _cached(tmp_cache)
    for request in (
        LLMRequest(prompt="p", temperature=0.5),
        LLMRequest(prompt="p", temperature=0.6),
        LLMRequest(prompt="q", temperature=0.5),
        LLMRequest(messages=(ChatMessage("user", "p"),), temperature=0.5),
        LLMRequest(prompt="p", temperature=0.5, stop=("\n",)),
        LLMRequest(prompt="p", temperature=0.5, seed=1),
    ):
        model.complete(request)
    assert len(inner.calls) == 6
    other = CachedModel(CountingModel(name="other"), LLMCache(tmp_cache))
    assert other.complete(LLMRequest(prompt="p", temperature=0.5)).cached_samples == 0


def test_replay_only_serves_hits_and_raises_on_a_miss(tmp_cache: str) -> None:
    """Replay mode answers recorded calls and refuses anything else with CacheMissError."""
    recorder, _ = _cached(tmp_cache)
    recorder.complete(LLMRequest(prompt="recorded", n=2))
    replay, inner = _cached(tmp_cache, CacheMode.REPLAY)
    assert replay.complete(LLMRequest(prompt="recorded", n=2)).cached_samples == 2
    with pytest.raises(CacheMissError, match="replay-only"):
        replay.complete(LLMRequest(prompt="never seen"))
    with pytest.raises(CacheMissError, match="sample 2"):
        replay.complete(LLMRequest(prompt="recorded", n=3))
    assert inner.calls == []
    assert isinstance(CacheMissError("x"), KeyError)


def test_off_mode_always_calls_the_model(tmp_cache: str) -> None:
    """With the cache off every call reaches the model and nothing is stored."""
    inner = CountingModel()
    model = CachedModel(inner, None, CacheMode.OFF)
    model.complete(LLMRequest(prompt="x"))
    model.complete(LLMRequest(prompt="x"))
    assert len(inner.calls) == 2
    with pytest.raises(ConfigError):
        CachedModel(inner, None, CacheMode.READ_WRITE)


def test_failed_call_stores_nothing(tmp_cache: str) -> None:
    """A call that raises leaves the cache as it was."""
    model, _ = _cached(tmp_cache, fail_with=LLMConnectionError("server down"))
    with pytest.raises(LLMConnectionError):
        model.complete(LLMRequest(prompt="x"))
    assert LLMCache(tmp_cache).stats().samples == 0


def test_info_goes_to_the_model_but_complete_hits_do_not(tmp_cache: str) -> None:
    """The wrapper is lazy: only misses and info() reach the wrapped model."""
    model, inner = _cached(tmp_cache)
    model.complete(LLMRequest(prompt="x"))
    model.complete(LLMRequest(prompt="x"))
    assert inner.info_calls == 0
    assert model.info().model == "counting"
    assert inner.info_calls == 1


def test_keys_are_sha256_hex_and_depend_on_index() -> None:
    """Keys are stable hex digests that differ per sample index."""
    identity = ModelIdentity("b", "m")
    rkey = request_key(identity, LLMRequest(prompt="x"))
    assert len(rkey) == 64 and int(rkey, 16) >= 0
    assert rkey == request_key(identity, LLMRequest(prompt="x", n=4))
    assert sample_key(rkey, 0) != sample_key(rkey, 1)


def test_file_is_wal_sqlite_with_schema_version(tmp_cache: str) -> None:
    """The cache is a real SQLite file in WAL mode carrying a schema name and version."""
    LLMCache(tmp_cache).close()
    with sqlite3.connect(tmp_cache) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        meta = dict(conn.execute("SELECT key, value FROM meta"))
    assert meta == {"schema": "nsplan-llm-cache", "version": "1"}


def test_a_file_that_is_not_sqlite_is_reported(tmp_path: Path) -> None:
    """A garbage file is detected as corrupt, never overwritten."""
    path = tmp_path / "junk.sqlite3"
    path.write_bytes(b"this is not a database at all" * 100)
    with pytest.raises(CacheCorruptError, match="not a valid SQLite"):
        LLMCache(path)
    assert path.read_bytes().startswith(b"this is not")


def test_a_foreign_sqlite_database_is_reported(tmp_path: Path) -> None:
    """Another program's SQLite file is refused, not reused."""
    path = tmp_path / "other.sqlite3"
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE t (x)")
    with pytest.raises(CacheCorruptError, match="not an nsplan LLM cache"):
        LLMCache(path)


def test_a_newer_schema_version_is_reported(tmp_cache: str) -> None:
    """A cache written by an incompatible schema version is refused."""
    LLMCache(tmp_cache).close()
    with sqlite3.connect(tmp_cache) as conn:
        conn.execute("UPDATE meta SET value = '99' WHERE key = 'version'")
    with pytest.raises(CacheCorruptError, match="version"):
        LLMCache(tmp_cache)


def test_a_tampered_entry_is_detected_not_replayed(tmp_cache: str) -> None:
    """A stored sample whose bytes changed fails its digest check on read."""
    model, _ = _cached(tmp_cache)
    model.complete(LLMRequest(prompt="x"))
    model.close()
    with sqlite3.connect(tmp_cache) as conn:
        conn.execute("UPDATE samples SET sample = replace(sample, '#0', '#9')")
    again, inner = _cached(tmp_cache)
    with pytest.raises(CacheCorruptError, match="damaged entry"):
        again.complete(LLMRequest(prompt="x"))
    assert inner.calls == []


def test_a_truncated_database_is_reported(tmp_cache: str) -> None:
    """A database file cut short is detected when opened."""
    model, _ = _cached(tmp_cache)
    for i in range(50):
        model.complete(LLMRequest(prompt=f"entry {i} " + "x" * 500))
    model.close()
    with sqlite3.connect(tmp_cache) as conn:
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = Path(tmp_cache).read_bytes()
    Path(tmp_cache).write_bytes(data[: len(data) // 2] + b"\x00" * 10)
    with pytest.raises(CacheCorruptError, match="malformed"):
        LLMCache(tmp_cache)


def test_stats_export_and_clear(tmp_cache: str) -> None:
    """Stats count samples per model; export yields JSON records; clear empties the file."""
    model, _ = _cached(tmp_cache)
    model.complete(LLMRequest(prompt="a", n=2))
    model.complete(LLMRequest(prompt="b"))
    cache = LLMCache(tmp_cache)
    stats = cache.stats()
    assert (stats.samples, stats.requests, stats.integrity) == (3, 2, "ok")
    assert stats.models == (("fake", "counting", 3),)
    entries = list(cache.entries())
    assert len(entries) == 3
    assert json.loads(json.dumps(entries[0]))["request"]["prompt"] == "a"
    assert cache.clear() == 3
    assert cache.stats().samples == 0


def test_two_processes_writing_at_once(tmp_path: Path) -> None:
    """Two spawned processes write the same file concurrently; nothing is lost or corrupted."""
    path = str(tmp_path / "shared.sqlite3")
    barrier = str(tmp_path / "go")
    LLMCache(path).close()  # both workers open an existing cache
    ctx = multiprocessing.get_context("spawn")
    count, shared = 150, 40
    with ctx.Pool(2) as pool:
        results = [
            pool.apply_async(cache_writer, (path, w, count, shared, barrier)) for w in (1, 2)
        ]
        time.sleep(0.5)  # let both children start and wait at the barrier
        Path(barrier).touch()
        written = [r.get(timeout=60) for r in results]
    # Each worker wrote its own items; the shared ones were stored exactly once between them.
    assert sum(written) == 2 * count + shared
    stats = LLMCache(path).stats()
    assert stats.samples == 2 * count + shared
    assert stats.integrity == "ok"


def test_two_processes_creating_the_file_at_once(tmp_path: Path) -> None:
    """Two processes that both find no file create one valid cache between them."""
    path = str(tmp_path / "fresh" / "new.sqlite3")
    barrier = str(tmp_path / "go")
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        results = [pool.apply_async(cache_writer, (path, w, 20, 5, barrier)) for w in (1, 2)]
        time.sleep(0.5)
        Path(barrier).touch()
        written = [r.get(timeout=60) for r in results]
    assert sum(written) == 45
    assert LLMCache(path).stats().samples == 45
    assert os.path.exists(path)


def test_request_keys_are_stable_across_releases() -> None:
    """Known requests keep their keys, so caches recorded earlier still answer them.

    The hashes were computed before the serialisers were renamed to ``to_record``; a change
    here orphans every recorded cache and must come with a new key version.
    """
    from nsplan.llm import ChatMessage

    identity = ModelIdentity("llama.cpp", "m.gguf", (("size", "1"),))
    chat = LLMRequest(messages=(ChatMessage("user", "Plan."),), temperature=0.5, stop=("\n",))
    assert request_key(identity, chat) == (
        "010df85f342f1787b4d50e12fa68b464e17e15fe7dd9f06e2579ae8fb2f303ad"
    )
    constrained = LLMRequest(prompt="(", grammar='root ::= "a"')
    assert request_key(identity, constrained) == (
        "0e5054749e71be7a8a1a9a9cd6ad4936894427ff19b7ab93755bb72f4a169ff4"
    )
