"""Run-directory records: atomic appends, torn lines, and refusing foreign configurations."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from nsplan.bench import BenchConfig, RecordStore, read_records
from nsplan.errors import ConfigError, InputError


def _config(**kw: object) -> BenchConfig:
    return BenchConfig.build(domains="gripper-new", ns="2", problems=1, methods="fd", **kw)  # type: ignore[arg-type]


def test_appended_records_are_whole_lines_and_remembered(tmp_path: Path) -> None:
    """Each record is one line; a reopened store knows which keys are done."""
    cfg = _config()
    store = RecordStore(tmp_path, cfg.to_record())
    store.append({"key": "a", "config_hash": cfg.config_hash, "success": True})
    store.append({"key": "b", "config_hash": cfg.config_hash, "success": False})
    data = (tmp_path / "results.jsonl").read_text()
    assert data.count("\n") == 2 and data.endswith("\n")
    again = RecordStore(tmp_path, cfg.to_record())
    assert again.done == {"a", "b"}
    assert json.loads((tmp_path / "run.json").read_text())["config_hash"] == cfg.config_hash


def test_a_torn_last_line_is_cut_and_reported(tmp_path: Path) -> None:
    """A last line without its newline (a crash mid-write) is dropped, so its run is redone."""
    cfg = _config()
    RecordStore(tmp_path, cfg.to_record()).append({"key": "a", "config_hash": cfg.config_hash})
    with (tmp_path / "results.jsonl").open("a") as f:
        f.write('{"key": "b", "config_ha')
    store = RecordStore(tmp_path, cfg.to_record())
    assert store.repaired and store.done == {"a"}
    assert len(read_records(tmp_path / "results.jsonl")) == 1


def test_records_of_another_configuration_are_refused(tmp_path: Path) -> None:
    """Another model, seed or limit in the same run directory is a clear error."""
    RecordStore(tmp_path, _config().to_record())
    with pytest.raises(ConfigError, match="time_limit_s"):
        RecordStore(tmp_path, _config(time_limit_s=5.0).to_record())


def test_a_file_where_the_run_directory_should_be_is_an_error(tmp_path: Path) -> None:
    """--out naming an existing file is refused before anything runs."""
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="run directory|not a directory"):
        RecordStore(tmp_path / "f", _config().to_record())
