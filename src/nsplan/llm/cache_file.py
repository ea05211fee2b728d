"""Open the cache file: an SQLite database in WAL mode, its schema, and what opening checks.

Opening fails at once, before any model is called, when the file is no nsplan cache, has
another schema version, or cannot be written (unless it is opened for reading only); an
error names the file and advises deleting it only when its contents are damaged. Kept apart
from the store (``cache_store``), which reads and writes entries through one connection.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from nsplan.errors import CacheCorruptError, CacheError, ConfigError, LLMResponseError
from nsplan.llm.types import Sample

__all__ = [
    "user_cache_root",
    "CACHE_SCHEMA",
    "CACHE_VERSION",
    "corrupt_error",
    "damage",
    "failed_error",
    "is_lock_error",
    "json_damage",
    "open_readonly",
    "open_readwrite",
    "transaction",
]


def user_cache_root(env: Mapping[str, str] | None = None) -> Path:
    """Return nsplan's folder in the user's cache, by the XDG base-directory rules.

    ``$XDG_CACHE_HOME/nsplan`` when that variable holds an absolute path (the specification
    says to ignore a relative one), else ``~/.cache/nsplan``: the LLM cache file's default
    folder, and where the policy keeps its converted base model.
    """
    source = os.environ if env is None else env
    xdg = source.get("XDG_CACHE_HOME", "")
    root = Path(xdg) if xdg and Path(xdg).is_absolute() else Path("~/.cache").expanduser()
    return root / "nsplan"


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


def is_lock_error(exc: BaseException) -> bool:
    text = str(exc).lower()
    return isinstance(exc, sqlite3.OperationalError) and ("locked" in text or "busy" in text)


def _is_access_error(exc: BaseException) -> bool:
    """Tell "this file or folder may not be written" apart from a damaged database."""
    text = str(exc).lower()
    return isinstance(exc, sqlite3.OperationalError) and (
        "readonly" in text or "read-only" in text or "unable to open" in text
    )


def damage(text: object, digest: object) -> str | None:
    """Return what is wrong with a stored sample, or None when it reads back as a Sample."""
    if not isinstance(text, str) or hashlib.sha256(text.encode()).hexdigest() != digest:
        return "digest mismatch"
    try:
        Sample.from_record(json.loads(text))
    except (ValueError, LLMResponseError) as exc:
        return f"not a stored sample: {exc}"
    return None


def json_damage(text: object) -> str | None:
    """Return what is wrong with a stored JSON object, or None."""
    try:
        data = json.loads(str(text)) if isinstance(text, str) else None
    except ValueError as exc:
        return f"not JSON: {exc}"
    return None if isinstance(data, dict) else "not a JSON object"


@contextmanager
def transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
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


def corrupt_error(path: Path, what: str, exc: BaseException | None = None) -> CacheCorruptError:
    """Name a damaged file: the one error that advises deleting it."""
    detail = f" ({exc})" if exc is not None else ""
    return CacheCorruptError(
        f"{path} {what}{detail}: it will not be used; delete it, or pass another --cache path"
    )


def failed_error(path: Path, what: str, exc: sqlite3.DatabaseError) -> CacheError:
    """Name a failed read or write; advise deleting the file only if it is damaged.

    A full disk, a lost permission or a lock says nothing against the file's contents.
    """
    text = str(exc).lower()
    if "malformed" in text or "not a database" in text or "corrupt" in text:
        return corrupt_error(path, what, exc)
    return CacheError(f"the cache {path} {what}: {exc}")


def _not_writable(path: Path, exc: BaseException) -> ConfigError:
    return ConfigError(
        f"the cache {path} cannot be written ({exc}): read it with --cache-mode "
        "replay, make it and its folder writable, or pass another --cache path"
    )


def open_readwrite(path: Path, busy_timeout_s: float) -> sqlite3.Connection:
    """Open (creating if absent) the cache file for reading and writing, checked."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CacheError(f"cannot create the cache folder {path.parent}: {exc}") from exc
    # SQLite answers "database is locked" at once, without waiting on its busy timeout,
    # while another process switches a new file to WAL; so opening retries for a while.
    deadline = time.monotonic() + busy_timeout_s
    pause = 0.005
    while True:
        try:
            return _connect(path, busy_timeout_s)
        except _Locked as locked:
            if time.monotonic() + pause > deadline:
                raise CacheError(f"the cache {path} stayed locked: {locked}") from None
        time.sleep(pause)
        pause = min(pause * 2, 0.25)


def _absent_sidecars(path: Path) -> list[Path]:
    """Return the -wal and -shm files that do not exist yet (opening may make them)."""
    sidecars = (Path(f"{path}-wal"), Path(f"{path}-shm"))
    return [p for p in sidecars if not p.exists()]


def _remove(made: list[Path]) -> None:
    """Remove the -wal and -shm files that opening a refused file made beside it."""
    for path in made:
        try:
            path.unlink(missing_ok=True)
        except OSError:
            pass


def _connect(path: Path, busy_timeout_s: float) -> sqlite3.Connection:
    made = _absent_sidecars(path)
    try:
        conn = sqlite3.connect(
            path, timeout=busy_timeout_s, isolation_level=None, check_same_thread=False
        )
    except sqlite3.Error as exc:
        raise _not_writable(path, exc) from exc
    try:
        conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout_s * 1000)}")
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
        if not tables:
            _initialise(conn)
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
        _check_schema(path, conn, tables)
        if conn.execute("PRAGMA journal_mode").fetchone()[0].lower() != "wal":
            conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = NORMAL")  # durable enough with WAL, much faster
        _check_writable(conn)
    except CacheCorruptError:
        conn.close()
        _remove(made)
        raise
    except ConfigError:
        conn.close()
        raise
    except sqlite3.DatabaseError as exc:
        conn.close()
        if is_lock_error(exc):
            raise _Locked(str(exc)) from exc
        if _is_access_error(exc):
            raise _not_writable(path, exc) from exc
        _remove(made)
        raise corrupt_error(path, "is not a valid SQLite database", exc) from exc
    return conn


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


def open_readonly(path: Path, busy_timeout_s: float) -> sqlite3.Connection:
    """Open for reading only; in a folder where SQLite cannot make its -shm file, immutable.

    A WAL database needs a shared-memory file beside it even to be read. Where the folder
    is read-only that file cannot be made, so nobody can be writing the database through
    WAL either, and it is opened as immutable (the unmerged tail of a left-over -wal file,
    if any, is then not seen: such entries read as misses, never as damaged ones).
    """
    uri = path.resolve().as_uri()
    made = _absent_sidecars(path)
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
            _check_schema(path, conn, tables)
        except CacheCorruptError:
            conn.close()
            _remove(made)
            raise
        except sqlite3.DatabaseError as exc:
            conn.close()
            if _is_access_error(exc) or is_lock_error(exc):
                last = exc
                continue
            _remove(made)
            raise corrupt_error(path, "is not a valid SQLite database", exc) from exc
        return conn
    raise CacheError(f"cannot open the cache {path} for reading: {last}")


def _initialise(conn: sqlite3.Connection) -> None:
    # WAL first, while the file is empty; then the tables, in one write transaction that a
    # concurrent creator waits on (and then finds the tables made).
    conn.execute("PRAGMA journal_mode = WAL")
    with transaction(conn):
        for statement in _DDL:
            conn.execute(statement)
        conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (CACHE_SCHEMA,))
        conn.execute("INSERT OR IGNORE INTO meta VALUES ('version', ?)", (str(CACHE_VERSION),))


def _check_schema(path: Path, conn: sqlite3.Connection, tables: set[str]) -> None:
    if not {"meta", "requests", "samples"} <= tables:
        raise corrupt_error(path, "is an SQLite database but not an nsplan LLM cache")
    meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
    if meta.get("schema") != CACHE_SCHEMA:
        raise corrupt_error(path, "is an SQLite database but not an nsplan LLM cache")
    if meta.get("version") != str(CACHE_VERSION):
        raise corrupt_error(
            path,
            f"has cache schema version {meta.get('version')!r}; this nsplan reads "
            f"version {CACHE_VERSION}",
        )
