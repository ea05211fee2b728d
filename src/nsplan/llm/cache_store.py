"""The cache file: an SQLite database of model samples, its schema, and its integrity checks.

The file is a real SQLite database in WAL mode with a busy timeout, so several processes (a
benchmark sweep) can read and write it at once. Each stored sample carries a sha256 of its
JSON, checked on every read: SQLite itself does not notice a flipped bit inside a value, and
a damaged entry must be reported, never replayed. Every write goes through ``_transaction``.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import CacheCorruptError, CacheError, ConfigError, LLMResponseError
from nsplan.llm.cache_keys import canonical_json, sample_key
from nsplan.llm.types import LLMRequest, ModelIdentity, Sample

__all__ = ["CACHE_SCHEMA", "CACHE_VERSION", "CacheStats", "LLMCache"]

CACHE_SCHEMA = "nsplan-llm-cache"
CACHE_VERSION = 1

_DDL = (
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS requests ("
    " request_key TEXT PRIMARY KEY, backend TEXT NOT NULL, model TEXT NOT NULL,"
    " identity TEXT NOT NULL, request TEXT NOT NULL, created REAL NOT NULL)",
    "CREATE TABLE IF NOT EXISTS samples ("
    " key TEXT PRIMARY KEY, request_key TEXT NOT NULL, sample_index INTEGER NOT NULL,"
    " sample TEXT NOT NULL, digest TEXT NOT NULL, created REAL NOT NULL)",
    "CREATE INDEX IF NOT EXISTS samples_by_request ON samples (request_key, sample_index)",
)


class _Locked(Exception):
    """Another process holds a lock that SQLite would not wait for."""


def _is_lock_error(exc: BaseException) -> bool:
    text = str(exc).lower()
    return isinstance(exc, sqlite3.OperationalError) and ("locked" in text or "busy" in text)


def _is_access_error(exc: BaseException) -> bool:
    """Tell "this file or folder may not be written" apart from a damaged database."""
    text = str(exc).lower()
    return isinstance(exc, sqlite3.OperationalError) and (
        "readonly" in text or "read-only" in text or "unable to open" in text
    )


def _damage(text: object, digest: object) -> str | None:
    """Return what is wrong with a stored sample, or None when it reads back as a Sample."""
    if not isinstance(text, str) or hashlib.sha256(text.encode()).hexdigest() != digest:
        return "digest mismatch"
    try:
        Sample.from_record(json.loads(text))
    except (ValueError, LLMResponseError) as exc:
        return f"not a stored sample: {exc}"
    return None


def _json_damage(text: object) -> str | None:
    """Return what is wrong with a stored JSON object, or None."""
    try:
        data = json.loads(str(text)) if isinstance(text, str) else None
    except ValueError as exc:
        return f"not JSON: {exc}"
    return None if isinstance(data, dict) else "not a JSON object"


@contextmanager
def _transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
    """Run the block as one write transaction: committed if it returns, rolled back if not.

    ``BEGIN IMMEDIATE`` takes the write lock up front, so two writers queue on the busy
    timeout instead of failing half-way through.
    """
    conn.execute("BEGIN IMMEDIATE")
    try:
        yield conn
        conn.execute("COMMIT")
    except BaseException:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        raise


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
        self._conn = self._open_readonly(busy_timeout_s) if readonly else self._open(busy_timeout_s)

    @property
    def path(self) -> Path:
        """Return the database file's path."""
        return self._path

    @property
    def readonly(self) -> bool:
        """Return True when the file was opened for reading only."""
        return self._readonly

    # -- opening --------------------------------------------------------------------------

    def _corrupt(self, what: str, exc: BaseException | None = None) -> CacheCorruptError:
        detail = f" ({exc})" if exc is not None else ""
        return CacheCorruptError(
            f"{self._path} {what}{detail}: it will not be used; delete it, or pass another "
            "--cache path"
        )

    def _failed(self, what: str, exc: sqlite3.DatabaseError) -> CacheError:
        """Name a failed read or write; advise deleting the file only if it is damaged.

        A full disk, a lost permission or a lock says nothing against the file's contents.
        """
        text = str(exc).lower()
        if "malformed" in text or "not a database" in text or "corrupt" in text:
            return self._corrupt(what, exc)
        return CacheError(f"the cache {self._path} {what}: {exc}")

    def _not_writable(self, exc: BaseException) -> ConfigError:
        return ConfigError(
            f"the cache {self._path} cannot be written ({exc}): read it with --cache-mode "
            "replay, make it and its folder writable, or pass another --cache path"
        )

    def _open(self, busy_timeout_s: float) -> sqlite3.Connection:
        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CacheError(f"cannot create the cache folder {self._path.parent}: {exc}") from exc
        # SQLite answers "database is locked" at once, without waiting on its busy timeout,
        # while another process switches a new file to WAL; so opening retries for a while.
        deadline = time.monotonic() + busy_timeout_s
        pause = 0.005
        while True:
            try:
                return self._connect(busy_timeout_s)
            except _Locked as locked:
                if time.monotonic() + pause > deadline:
                    raise CacheError(f"the cache {self._path} stayed locked: {locked}") from None
            time.sleep(pause)
            pause = min(pause * 2, 0.25)

    def _absent_sidecars(self) -> list[Path]:
        """Return the -wal and -shm files that do not exist yet (opening may make them)."""
        sidecars = (Path(f"{self._path}-wal"), Path(f"{self._path}-shm"))
        return [p for p in sidecars if not p.exists()]

    @staticmethod
    def _remove(made: list[Path]) -> None:
        """Remove the -wal and -shm files that opening a refused file made beside it."""
        for path in made:
            try:
                path.unlink(missing_ok=True)
            except OSError:
                pass

    def _connect(self, busy_timeout_s: float) -> sqlite3.Connection:
        made = self._absent_sidecars()
        try:
            conn = sqlite3.connect(
                self._path, timeout=busy_timeout_s, isolation_level=None, check_same_thread=False
            )
        except sqlite3.Error as exc:
            raise self._not_writable(exc) from exc
        try:
            conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout_s * 1000)}")
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
            if not tables:
                self._initialise(conn)
                tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
            self._check_schema(conn, tables)
            if conn.execute("PRAGMA journal_mode").fetchone()[0].lower() != "wal":
                conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("PRAGMA synchronous = NORMAL")  # durable enough with WAL, much faster
            self._check_writable(conn)
        except CacheCorruptError:
            conn.close()
            self._remove(made)
            raise
        except ConfigError:
            conn.close()
            raise
        except sqlite3.DatabaseError as exc:
            conn.close()
            if _is_lock_error(exc):
                raise _Locked(str(exc)) from exc
            if _is_access_error(exc):
                raise self._not_writable(exc) from exc
            self._remove(made)
            raise self._corrupt("is not a valid SQLite database", exc) from exc
        return conn

    @staticmethod
    def _check_writable(conn: sqlite3.Connection) -> None:
        """Write to the file and roll back, so a read-only file fails now, not after a call.

        SQLite opens a file it may not write read-only without saying so, and only the first
        real write fails; ``BEGIN IMMEDIATE`` alone succeeds.
        """
        conn.execute("BEGIN IMMEDIATE")
        try:
            conn.execute("UPDATE meta SET value = value WHERE key = 'schema'")
        finally:
            if conn.in_transaction:
                conn.execute("ROLLBACK")

    def _open_readonly(self, busy_timeout_s: float) -> sqlite3.Connection:
        """Open for reading only; in a folder where SQLite cannot make its -shm file, immutable.

        A WAL database needs a shared-memory file beside it even to be read. Where the folder
        is read-only that file cannot be made, so nobody can be writing the database through
        WAL either, and it is opened as immutable (the unmerged tail of a left-over -wal file,
        if any, is then not seen: such entries read as misses, never as damaged ones).
        """
        uri = self._path.resolve().as_uri()
        made = self._absent_sidecars()
        last: sqlite3.Error | None = None
        for query in ("?mode=ro", "?mode=ro&immutable=1"):
            try:
                conn = sqlite3.connect(
                    uri + query,
                    uri=True,
                    timeout=busy_timeout_s,
                    isolation_level=None,
                    check_same_thread=False,
                )
            except sqlite3.Error as exc:
                last = exc
                continue
            try:
                conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout_s * 1000)}")
                tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
                self._check_schema(conn, tables)
            except CacheCorruptError:
                conn.close()
                self._remove(made)
                raise
            except sqlite3.DatabaseError as exc:
                conn.close()
                if _is_access_error(exc) or _is_lock_error(exc):
                    last = exc
                    continue
                self._remove(made)
                raise self._corrupt("is not a valid SQLite database", exc) from exc
            return conn
        raise CacheError(f"cannot open the cache {self._path} for reading: {last}")

    @staticmethod
    def _initialise(conn: sqlite3.Connection) -> None:
        # WAL first, while the file is empty; then the tables, in one write transaction that a
        # concurrent creator waits on (and then finds the tables made).
        conn.execute("PRAGMA journal_mode = WAL")
        with _transaction(conn):
            for statement in _DDL:
                conn.execute(statement)
            conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (CACHE_SCHEMA,))
            conn.execute("INSERT OR IGNORE INTO meta VALUES ('version', ?)", (str(CACHE_VERSION),))

    def _check_schema(self, conn: sqlite3.Connection, tables: set[str]) -> None:
        if not {"meta", "requests", "samples"} <= tables:
            raise self._corrupt("is an SQLite database but not an nsplan LLM cache")
        meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        if meta.get("schema") != CACHE_SCHEMA:
            raise self._corrupt("is an SQLite database but not an nsplan LLM cache")
        if meta.get("version") != str(CACHE_VERSION):
            raise self._corrupt(
                f"has cache schema version {meta.get('version')!r}; this nsplan reads "
                f"version {CACHE_VERSION}"
            )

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
            raise self._failed("cannot be read", exc) from exc
        found: dict[str, Sample] = {}
        for key, text, digest in rows:
            found[key] = self._verified(key, text, digest)
        return found

    def _verified(self, key: str, text: object, digest: object) -> Sample:
        """Return the stored sample, or raise CacheCorruptError naming what is wrong with it.

        The one check behind every read, ``entries`` and ``stats``, so that they agree.
        """
        problem = _damage(text, digest)
        if problem is not None:
            raise self._corrupt(f"holds a damaged entry (key {key[:16]}...: {problem})")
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
            with self._lock, _transaction(self._conn) as c:
                c.execute("INSERT OR IGNORE INTO requests VALUES (?, ?, ?, ?, ?, ?)", req_row)
                before = c.total_changes
                c.executemany("INSERT OR IGNORE INTO samples VALUES (?, ?, ?, ?, ?, ?)", rows)
                added = c.total_changes - before
        except sqlite3.DatabaseError as exc:
            if _is_lock_error(exc):
                raise CacheError(f"the cache {self._path} stayed locked: {exc}") from exc
            raise self._failed("cannot be written", exc) from exc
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
                    if (problem := _damage(text, digest)) is not None
                ]
                damaged += [
                    (key, problem)
                    for key, identity, request in c.execute(
                        "SELECT request_key, identity, request FROM requests ORDER BY request_key"
                    )
                    if (problem := _json_damage(identity) or _json_damage(request)) is not None
                ]
        except sqlite3.DatabaseError as exc:
            raise self._failed("cannot be read", exc) from exc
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
            raise self._failed("cannot be read", exc) from exc
        for key, rkey, identity, request, index, sample, digest, created in rows:
            self._verified(key, sample, digest)
            problem = _json_damage(identity) or _json_damage(request)
            if problem is not None:
                raise self._corrupt(f"holds a damaged request (key {rkey[:16]}...: {problem})")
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
                with _transaction(self._conn) as c:
                    n = c.execute("SELECT COUNT(*) FROM samples").fetchone()[0]
                    c.execute("DELETE FROM samples")
                    c.execute("DELETE FROM requests")
                try:  # give the space back; harmless to skip while another process reads
                    c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
                    c.execute("VACUUM")
                except sqlite3.OperationalError:
                    pass
        except sqlite3.DatabaseError as exc:
            raise self._failed("cannot be written", exc) from exc
        return int(n)
