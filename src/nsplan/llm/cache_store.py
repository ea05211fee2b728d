"""The cache store: model samples in an SQLite file, read back only when they check out.

The file is a real SQLite database in WAL mode with a busy timeout, so several processes (a
benchmark sweep) can read and write it at once; opening it (schema, version, writability) is
``cache_file``'s job. Each stored sample carries a sha256 of its JSON, checked on every read:
SQLite itself does not notice a flipped bit inside a value, and a damaged entry must be
reported, never replayed. Every write goes through ``cache_file.transaction``.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import CacheError, ConfigError
from nsplan.llm.cache_file import (
    CACHE_SCHEMA,
    CACHE_VERSION,
    corrupt_error,
    damage,
    failed_error,
    is_lock_error,
    json_damage,
    open_readonly,
    open_readwrite,
    transaction,
)
from nsplan.llm.cache_keys import canonical_json, sample_key
from nsplan.llm.types import LLMRequest, ModelIdentity, Sample

__all__ = ["CACHE_SCHEMA", "CACHE_VERSION", "CacheStats", "LLMCache"]


@dataclass(frozen=True, slots=True)
class CacheStats:
    """What ``nsplan llm cache stats`` reports."""

    path: str
    samples: int
    requests: int
    size_bytes: int
    journal_mode: str
    integrity: str
    models: tuple[tuple[str, str, int], ...]  # (backend, model, samples)

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "path": self.path,
            "samples": self.samples,
            "requests": self.requests,
            "size_bytes": self.size_bytes,
            "journal_mode": self.journal_mode,
            "integrity": self.integrity,
            "models": [{"backend": b, "model": m, "samples": n} for b, m, n in self.models],
        }


class LLMCache:
    """The SQLite cache file; opening it checks that it is one (and that it can be written).

    ``readonly=True`` opens an existing file for reading only, as replay, ``stats`` and
    ``export`` need: it works in a read-only folder and never creates or changes a file.
    Otherwise the file is created if absent (unless ``create=False``), and opening fails at
    once, before any model is called, when it cannot be written.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        readonly: bool = False,
        create: bool = True,
        busy_timeout_s: float = 30.0,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self._path = Path(path)
        self._readonly = readonly
        self._clock = clock
        self._lock = threading.Lock()
        if self._path.is_dir():
            raise ConfigError(f"cache path {self._path} is a directory; pass a file path")
        if (readonly or not create) and not self._path.exists():
            raise ConfigError(
                f"the cache file {self._path} does not exist (check the --cache path or "
                "$NSPLAN_CACHE; record one first with --cache-mode rw)"
            )
        opener = open_readonly if readonly else open_readwrite
        self._conn = opener(self._path, busy_timeout_s)

    @property
    def path(self) -> Path:
        """Return the database file's path."""
        return self._path

    @property
    def readonly(self) -> bool:
        """Return True when the file was opened for reading only."""
        return self._readonly

    def close(self) -> None:
        """Close the database connection."""
        with self._lock:
            self._conn.close()

    def __enter__(self) -> LLMCache:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- reading and writing ----------------------------------------------------------------

    def get_many(self, keys: Iterable[str]) -> dict[str, Sample]:
        """Return the stored samples among ``keys`` (verified against their digests)."""
        wanted = list(keys)
        if not wanted:
            return {}
        marks = ",".join("?" * len(wanted))
        try:
            with self._lock:
                rows = self._conn.execute(
                    f"SELECT key, sample, digest FROM samples WHERE key IN ({marks})", wanted
                ).fetchall()
        except sqlite3.DatabaseError as exc:
            raise failed_error(self._path, "cannot be read", exc) from exc
        found: dict[str, Sample] = {}
        for key, text, digest in rows:
            found[key] = self._verified(key, text, digest)
        return found

    def _verified(self, key: str, text: object, digest: object) -> Sample:
        """Return the stored sample, or raise CacheCorruptError naming what is wrong with it.

        The one check behind every read, ``entries`` and ``stats``, so that they agree.
        """
        problem = damage(text, digest)
        if problem is not None:
            raise corrupt_error(self._path, f"holds a damaged entry (key {key[:16]}...: {problem})")
        return Sample.from_record(json.loads(str(text)), cached=True)

    def put(
        self,
        req_key: str,
        identity: ModelIdentity,
        request: LLMRequest,
        samples: Iterable[Sample],
    ) -> int:
        """Store samples of one request in one transaction; return how many were new.

        A sample already stored (another process got there first) is left as it is. A sample
        the deadline cut short (``FinishReason.TIME``) is skipped: replayed, it would pass for
        the model's whole answer.
        """
        if self._readonly:
            raise ConfigError(f"the cache {self._path} was opened read-only: nothing is stored")
        now = self._clock()
        rows = []
        for s in samples:
            if s.timed_out:
                continue
            text = canonical_json(s.to_record())
            digest = hashlib.sha256(text.encode()).hexdigest()
            rows.append((sample_key(req_key, s.index), req_key, s.index, text, digest, now))
        if not rows:
            return 0
        req_row = (
            req_key,
            identity.backend,
            identity.model,
            canonical_json(identity.to_record()),
            canonical_json(request.cache_form()),
            now,
        )
        try:
            with self._lock, transaction(self._conn) as c:
                c.execute("INSERT OR IGNORE INTO requests VALUES (?, ?, ?, ?, ?, ?)", req_row)
                before = c.total_changes
                c.executemany("INSERT OR IGNORE INTO samples VALUES (?, ?, ?, ?, ?, ?)", rows)
                added = c.total_changes - before
        except sqlite3.DatabaseError as exc:
            if is_lock_error(exc):
                raise CacheError(f"the cache {self._path} stayed locked: {exc}") from exc
            raise failed_error(self._path, "cannot be written", exc) from exc
        return added

    # -- maintenance ------------------------------------------------------------------------

    def stats(self) -> CacheStats:
        """Count entries, per model, and check the file as every read checks it.

        ``integrity`` is "ok" only when SQLite's quick check passes and every entry passes the
        check that ``get_many`` and ``entries`` apply, so that stats never calls "ok" a file
        that a replay or an export rejects.
        """
        try:
            with self._lock:
                c = self._conn
                samples = c.execute("SELECT COUNT(*) FROM samples").fetchone()[0]
                requests = c.execute("SELECT COUNT(*) FROM requests").fetchone()[0]
                models = c.execute(
                    "SELECT r.backend, r.model, COUNT(s.key) FROM requests r "
                    "JOIN samples s ON s.request_key = r.request_key "
                    "GROUP BY r.backend, r.model ORDER BY r.backend, r.model"
                ).fetchall()
                journal = c.execute("PRAGMA journal_mode").fetchone()[0]
                checks = [str(r[0]) for r in c.execute("PRAGMA quick_check")]
                damaged = [
                    (key, problem)
                    for key, text, digest in c.execute(
                        "SELECT key, sample, digest FROM samples ORDER BY key"
                    )
                    if (problem := damage(text, digest)) is not None
                ]
                damaged += [
                    (key, problem)
                    for key, identity, request in c.execute(
                        "SELECT request_key, identity, request FROM requests ORDER BY request_key"
                    )
                    if (problem := json_damage(identity) or json_damage(request)) is not None
                ]
        except sqlite3.DatabaseError as exc:
            raise failed_error(self._path, "cannot be read", exc) from exc
        size = sum(
            p.stat().st_size
            for p in (self._path, Path(f"{self._path}-wal"), Path(f"{self._path}-shm"))
            if p.exists()
        )
        if damaged:
            key, problem = damaged[0]
            checks = [c for c in checks if c != "ok"]
            checks.append(f"{len(damaged)} damaged entries (first: key {key[:16]}...: {problem})")
        return CacheStats(
            path=str(self._path),
            samples=int(samples),
            requests=int(requests),
            size_bytes=size,
            journal_mode=str(journal),
            integrity="; ".join(checks),
            models=tuple((str(b), str(m), int(n)) for b, m, n in models),
        )

    def entries(self) -> Iterator[dict[str, Any]]:
        """Yield every stored sample with its request and model, as JSON-able records."""
        query = (
            "SELECT s.key, s.request_key, r.identity, r.request, s.sample_index, s.sample,"
            " s.digest, s.created FROM samples s JOIN requests r ON r.request_key = s.request_key"
            " ORDER BY s.created, s.request_key, s.sample_index"
        )
        try:
            with self._lock:
                rows = self._conn.execute(query).fetchall()
        except sqlite3.DatabaseError as exc:
            raise failed_error(self._path, "cannot be read", exc) from exc
        for key, rkey, identity, request, index, sample, digest, created in rows:
            self._verified(key, sample, digest)
            problem = json_damage(identity) or json_damage(request)
            if problem is not None:
                raise corrupt_error(
                    self._path, f"holds a damaged request (key {rkey[:16]}...: {problem})"
                )
            yield {
                "key": key,
                "request_key": rkey,
                "identity": json.loads(identity),
                "request": json.loads(request),
                "sample_index": index,
                "sample": json.loads(sample),
                "created": created,
            }

    def clear(self) -> int:
        """Delete every entry; return how many samples were deleted."""
        if self._readonly:
            raise ConfigError(f"the cache {self._path} was opened read-only: nothing is cleared")
        try:
            with self._lock:
                with transaction(self._conn) as c:
                    n = c.execute("SELECT COUNT(*) FROM samples").fetchone()[0]
                    c.execute("DELETE FROM samples")
                    c.execute("DELETE FROM requests")
                try:  # give the space back; harmless to skip while another process reads
                    c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
                    c.execute("VACUUM")
                except sqlite3.OperationalError:
                    pass
        except sqlite3.DatabaseError as exc:
            raise failed_error(self._path, "cannot be written", exc) from exc
        return int(n)
