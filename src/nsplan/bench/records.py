"""The run directory's records: RUNDIR/results.jsonl, one JSON object a line, and RUNDIR/run.json.

Each record is appended with a single ``write`` of the whole line (newline included) on a
file opened with ``O_APPEND`` and then fsync'ed, so a killed run leaves either the whole
line or none of it. A crash of the machine in the middle of a write could still leave a
torn last line; ``RecordStore`` detects it on open (the file does not end with a newline),
cuts it off and says so, so that a resumed run re-plans that item instead of failing to
read the file. Reports read the records alone.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError, InputError

__all__ = ["RUN_FILE", "RESULTS_FILE", "RecordStore", "read_records"]

RESULTS_FILE = "results.jsonl"
RUN_FILE = "run.json"


def read_records(path: Path) -> list[dict[str, Any]]:
    """Read every complete record of a results file (a torn last line is skipped)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError as exc:
        raise InputError(f"{path}: no such records file") from exc
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    records: list[dict[str, Any]] = []
    lines = data.split(b"\n")
    complete = lines[:-1]  # the part after the last newline is empty or torn
    for number, line in enumerate(complete, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as exc:
            raise InputError(f"{path}: line {number} is not a JSON record: {exc}") from exc
        if not isinstance(record, dict) or "key" not in record:
            raise InputError(f"{path}: line {number} is not an nsplan bench record")
        problem = _field_problem(record)
        if problem is not None:
            raise InputError(f"{path}: line {number}: {problem}")
        records.append(record)
    return records


#: Fields a report computes with: integers (null allowed but for ``n``), and numbers that may
#: be null (not measured).
_INT_FIELDS = ("n", "index", "seed", "plan_length", "optimal_length")
_NUMBER_FIELDS = ("time_total_s", "prompt_tokens", "completion_tokens")


def _field_problem(record: dict[str, Any]) -> str | None:
    """Say what is wrong with a field the report computes with, or return None.

    JSON gives ``NaN`` and ``"three"`` as readily as ``3``; caught here, they are named by
    line and field instead of surfacing as a traceback (or a silent NaN) in a report.
    """
    for name in _INT_FIELDS:
        if name not in record or (record[name] is None and name != "n"):
            continue
        value = record[name]
        if isinstance(value, bool) or not isinstance(value, int):
            return f"field {name!r} must be an integer, not {json.dumps(value)}"
    for name in _NUMBER_FIELDS:
        value = record.get(name)
        if value is None:
            continue
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not number or not math.isfinite(value):
            return f"field {name!r} must be a finite number or null, not {json.dumps(value)}"
    return None


class RecordStore:
    """Append-only records of one run directory, with the keys already done."""

    def __init__(self, run_dir: Path, run_config: dict[str, Any]) -> None:
        """Open (or create) ``run_dir`` for the configuration ``run_config``.

        A directory holding records of another item configuration (``config_hash``) is
        refused: its records would not be comparable with the new ones.
        """
        self.run_dir = run_dir
        self.path = run_dir / RESULTS_FILE
        self.repaired = False
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create run directory {run_dir}: {exc.strerror}") from exc
        if not run_dir.is_dir():
            raise InputError(f"{run_dir} is not a directory")
        self._check_run_file(run_config)
        self._cut_torn_line()
        self.records = read_records(self.path) if self.path.exists() else []
        for record in self.records:
            if record.get("config_hash") != run_config["config_hash"]:
                raise ConfigError(
                    f"{self.path} holds records of another configuration (config_hash "
                    f"{record.get('config_hash')} vs {run_config['config_hash']}): "
                    "use another --out directory"
                )
        self.done = {str(r["key"]) for r in self.records}
        self._write_json(run_dir / RUN_FILE, run_config)

    def _check_run_file(self, run_config: dict[str, Any]) -> None:
        run_file = self.run_dir / RUN_FILE
        if not run_file.exists():
            return
        try:
            old = json.loads(run_file.read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"{run_file}: not a readable run file: {exc}") from exc
        if not isinstance(old, dict) or old.get("config_hash") != run_config["config_hash"]:
            changed = sorted(
                k
                for k in ("llm", "seed", "time_limit_s", "memory_mb")
                if not isinstance(old, dict) or old.get(k) != run_config.get(k)
            )
            raise ConfigError(
                f"{self.run_dir} holds a run of another configuration "
                f"(differs in: {', '.join(changed) or 'config_hash'}): use another --out"
            )

    def _cut_torn_line(self) -> None:
        if not self.path.exists():
            return
        with self.path.open("rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)
                self.repaired = True

    def append(self, record: dict[str, Any]) -> None:
        """Append one record atomically (one write of the whole line, then fsync)."""
        line = (json.dumps(record, sort_keys=True, ensure_ascii=False) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, line)
            if written != len(line):  # a full disk: undo the partial line
                os.ftruncate(fd, os.lseek(fd, 0, os.SEEK_END) - written)
                raise OSError(f"short write to {self.path} ({written} of {len(line)} bytes)")
            os.fsync(fd)
        finally:
            os.close(fd)
        self.records.append(record)
        self.done.add(str(record["key"]))

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.records)

    @staticmethod
    def _write_json(path: Path, data: dict[str, Any]) -> None:
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", "utf-8")
        os.replace(tmp, path)
