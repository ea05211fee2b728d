"""Cache files as users meet them: read-only folders and files, mistyped paths, damaged entries,
and the default location (issue 8, item 7)."""

from __future__ import annotations

import io
import json
import sqlite3
from pathlib import Path

import pytest

from llm.llm_stub import CountingModel
from llm.unprivileged import run_unprivileged, shared_folder
from nsplan.cli import main
from nsplan.cli.llm_cmd import add_llm_arguments, cache_path, model_from_args
from nsplan.errors import ConfigError
from nsplan.llm import CachedModel, CacheMode, LLMCache, LLMRequest


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def _record(path: Path, *prompts: str) -> None:
    model = CachedModel(CountingModel(), LLMCache(path))
    for prompt in prompts:
        model.complete(LLMRequest(prompt=prompt, n=2))
    model.close()


def test_replay_reads_a_healthy_cache_in_a_read_only_folder() -> None:
    """Replay, stats and export of a sound cache in a read-only folder work and change nothing.

    SQLite cannot create its -shm file there; the cache must still be read, and never be
    called "not a valid SQLite database ... delete it".
    """
    with shared_folder() as root:
        folder = root / "ro"
        folder.mkdir()
        path = folder / "llm.sqlite3"
        _record(path, "recorded")
        path.chmod(0o444)
        folder.chmod(0o555)
        before = sorted(p.name for p in folder.iterdir())

        def replay() -> object:
            inner = CountingModel()
            model = CachedModel(inner, LLMCache(path, readonly=True), CacheMode.REPLAY)
            done = model.complete(LLMRequest(prompt="recorded", n=2))
            stats = LLMCache(path, readonly=True).stats()
            exported = list(LLMCache(path, readonly=True).entries())
            return [done.cached_samples, len(inner.calls), stats.integrity, len(exported)]

        assert run_unprivileged(replay) == {"value": [2, 0, "ok", 2]}

        def cli() -> object:
            argv = ["--cache", str(path)]
            return [
                _run("llm", "cache", "stats", *argv)[0],
                _run("llm", "cache", "export", *argv)[0],
            ]

        assert run_unprivileged(cli) == {"value": [0, 0]}
        assert sorted(p.name for p in folder.iterdir()) == before


def test_rw_mode_on_a_read_only_cache_fails_before_the_model_is_called() -> None:
    """A cache file that cannot be written is refused when opened in rw mode, not after a call."""
    with shared_folder() as root:
        path = root / "llm.sqlite3"
        _record(path, "recorded")
        path.chmod(0o444)

        def record_more() -> object:
            inner = CountingModel()
            try:
                model = CachedModel(inner, LLMCache(path), CacheMode.READ_WRITE)
                model.complete(LLMRequest(prompt="new"))
            except ConfigError as exc:
                return ["ConfigError", str(exc), len(inner.calls)]
            return ["no error", "", len(inner.calls)]

        result = run_unprivileged(record_more)["value"]
        assert result[0] == "ConfigError" and result[2] == 0, result
        assert "cannot be written" in result[1] and "replay" in result[1]
        assert "delete" not in result[1]


def test_a_read_only_cache_object_cannot_back_rw_mode(tmp_path: Path) -> None:
    """CachedModel refuses rw mode over a cache opened read-only (nothing could be stored)."""
    path = tmp_path / "llm.sqlite3"
    _record(path, "x")
    with pytest.raises(ConfigError, match="read-only"):
        CachedModel(CountingModel(), LLMCache(path, readonly=True), CacheMode.READ_WRITE)


def _tamper(path: Path, sql: str) -> None:
    with sqlite3.connect(path) as conn:
        conn.execute(sql)


@pytest.mark.parametrize(
    "sql",
    [
        "UPDATE samples SET sample = replace(sample, '#0', '#9')",  # digest mismatch
        "UPDATE requests SET request = '{not json'",  # a damaged request row
    ],
)
def test_stats_integrity_agrees_with_replay_and_export(tmp_path: Path, sql: str) -> None:
    """stats says "ok" exactly when export (and replay) accept the file; else it exits 3."""
    path = tmp_path / "llm.sqlite3"
    _record(path, "a", "b")
    argv = ["--cache", str(path)]
    code, out, _ = _run("llm", "cache", "stats", *argv)
    assert code == 0 and "integrity:  ok" in out
    assert _run("llm", "cache", "export", *argv)[0] == 0
    _tamper(path, sql)
    export_code, _, export_err = _run("llm", "cache", "export", *argv)
    assert export_code == 3 and "damaged" in export_err
    code, out, err = _run("llm", "cache", "stats", *argv)
    assert code == 3 and "damaged" in err
    assert "integrity:  ok" not in out and "damaged entries" in out
    code, out, _ = _run("llm", "cache", "stats", *argv, "--json")
    assert code == 3 and json.loads(out)["integrity"] != "ok"


@pytest.mark.parametrize(
    "argv",
    [
        ["llm", "cache", "stats"],
        ["llm", "cache", "export"],
        ["llm", "cache", "clear"],
        [
            "llm",
            "complete",
            "x",
            "--cache-mode",
            "replay",
            "--llm",
            "openai:m?retries=0",
            "--llm-base-url",
            "http://127.0.0.1:9/v1",
        ],  # fmt: skip
    ],
)
def test_a_mistyped_cache_path_is_reported_and_never_created(
    tmp_path: Path, argv: list[str]
) -> None:
    """stats, export, clear and replay on a missing file say so (exit 2) and create nothing."""
    missing = tmp_path / "typo" / "lmm.sqlite3"
    code, _, err = _run(*argv, "--cache", str(missing))
    assert code == 2, err
    assert "does not exist" in err and str(missing) in err
    assert not missing.exists() and not missing.parent.exists()


def test_default_cache_location_honours_xdg_cache_home(tmp_path: Path) -> None:
    """Without --cache or $NSPLAN_CACHE the file is $XDG_CACHE_HOME/nsplan/llm.sqlite3."""
    import argparse

    parser = argparse.ArgumentParser()
    add_llm_arguments(parser)
    args = parser.parse_args([])
    assert cache_path(args, env={"XDG_CACHE_HOME": str(tmp_path)}) == (
        tmp_path / "nsplan" / "llm.sqlite3"
    )
    home = Path("~/.cache/nsplan/llm.sqlite3").expanduser()
    assert cache_path(args, env={}) == home
    assert cache_path(args, env={"XDG_CACHE_HOME": "relative/dir"}) == home  # XDG: ignore
    assert cache_path(args, env={"XDG_CACHE_HOME": str(tmp_path), "NSPLAN_CACHE": "/x/c"}) == (
        Path("/x/c")
    )
    model = model_from_args(
        parser.parse_args(["--llm", "openai:m"]), env={"XDG_CACHE_HOME": str(tmp_path)}
    )
    assert isinstance(model, CachedModel) and model.cache is not None
    assert model.cache.path == tmp_path / "nsplan" / "llm.sqlite3"
    model.close()


def test_a_full_disk_is_not_called_a_damaged_cache(tmp_path: Path) -> None:
    """A write that fails for room (SQLITE_FULL) is a CacheError that keeps the file, and the
    file stays sound; it is never reported as corrupt with advice to delete it."""
    from nsplan.errors import CacheCorruptError, CacheError

    path = tmp_path / "llm.sqlite3"
    _record(path, "kept")
    cache = LLMCache(path)
    pages = cache._conn.execute("PRAGMA page_count").fetchone()[0]
    cache._conn.execute(f"PRAGMA max_page_count = {pages}")  # the disk is now "full"
    model = CachedModel(CountingModel(), cache)
    with pytest.raises(CacheError) as info:
        model.complete(LLMRequest(prompt="big " * 5000))
    assert not isinstance(info.value, CacheCorruptError)
    assert "full" in str(info.value) and "delete" not in str(info.value)
    cache.close()
    assert LLMCache(path, readonly=True).stats().integrity == "ok"
