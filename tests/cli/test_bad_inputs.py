"""Bad input outside ``nsplan plan`` is refused before any work (issue 19, hardening).

Each case runs ``main(argv)`` in a scratch folder and expects its exit code, exactly one
error line on stderr (or argparse's usage line and its error line), no traceback, and none
of the case's output paths afterwards: a refused command writes nothing.
"""

from __future__ import annotations

import io
import os
import signal
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

import pytest

from nsplan.cli.main import main

DATA = Path(__file__).resolve().parents[1] / "data"
BW = DATA / "blocksworld"  # the IPC-2000 4-operator form
#: A folder nobody can create a file in, root included.
UNWRITABLE = "/proc"


class _Unhandled(Exception):
    """A command ended by an exception instead of an exit code."""


def _run(argv: list[str]) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    try:
        code = main(argv, out, err)
    except BaseException as exc:  # the defect itself: report it as a failed case
        raise _Unhandled(f"{type(exc).__name__}: {exc}") from exc
    return code, err.getvalue()


def _check(argv: list[str], code: int, absent: tuple[str, ...], usage: bool) -> str:
    got, err = _run(argv)
    lines = err.splitlines()
    assert "Traceback" not in err
    assert got == code, err
    if usage:  # argparse's usage error: the usage line, then "nsplan ...: error: ..."
        assert len(lines) >= 2 and lines[0].startswith("usage:"), err
        assert lines[-1].startswith("nsplan") and ": error: " in lines[-1], err
    else:
        assert len(lines) == 1 and lines[0].startswith("nsplan"), err
    for path in absent:
        assert not os.path.lexists(path), f"{path} was left behind"
    return err


@pytest.fixture(autouse=True)
def _scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Run every case in an empty folder, with a file and a folder to misuse."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("NSPLAN_CACHE", raising=False)
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "garbage.sqlite3").write_bytes(b"not an sqlite file at all\n" * 40)
    yield tmp_path


# -- simulate -------------------------------------------------------------------------------

_SIM = ["simulate", str(BW / "domain.pddl"), str(BW / "p01.pddl"), "--plan", str(BW / "p01.plan")]

SIMULATE = [
    ("fps-zero", ["--out", "S", "--fps", "0"], 2, ("S",), True),
    ("fps-nan", ["--out", "S", "--fps", "nan"], 2, ("S",), True),
    ("fps-negative", ["--out", "S", "--fps", "-5"], 2, ("S",), True),
    ("fps-inf", ["--out", "S", "--fps", "inf"], 2, ("S",), True),
    ("fps-huge", ["--out", "S", "--fps", "1e9"], 2, ("S",), True),
    ("step-limit-nan", ["--out", "S", "--step-time-limit", "nan"], 2, ("S",), True),
    (
        "out-unwritable",
        ["--out", f"{UNWRITABLE}/nsplan-sim"],
        2,
        (f"{UNWRITABLE}/nsplan-sim",),
        False,
    ),
    ("out-under-a-file", ["--out", "afile/S"], 2, ("afile/S",), False),
    ("out-is-a-file", ["--out", "afile"], 2, (), False),
]


@pytest.mark.parametrize(
    ("argv", "code", "absent", "usage"),
    [pytest.param(a, c, p, u, id=i) for i, a, c, p, u in SIMULATE],
)
def test_simulate_refuses(argv: list[str], code: int, absent: tuple[str, ...], usage: bool) -> None:
    """Bad fps, step limits and output folders are refused before the simulator starts."""
    _check([*_SIM, "--no-video", *argv], code, absent, usage)
    assert Path("afile").read_text() == "not a folder\n"


def test_simulate_sigterm_leaves_no_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGTERM during a run removes the half-written folder and exits 128 + 15."""
    pytest.importorskip("pybullet", reason="needs the PyBullet extra (nsplan[sim])")
    import nsplan.sim.run as run

    perceive = run._perceive

    def perceive_then_terminate(*args: object, **kwargs: object) -> list[str]:
        files = perceive(*args, **kwargs)  # type: ignore[arg-type]
        os.kill(os.getpid(), signal.SIGTERM)
        return files

    def unhandled(signum: int, frame: FrameType | None) -> None:
        raise _Unhandled("SIGTERM reached the default handler")  # would kill pytest

    monkeypatch.setattr(run, "_perceive", perceive_then_terminate)
    previous = signal.signal(signal.SIGTERM, unhandled)
    try:
        err = _check([*_SIM, "--no-video", "--out", "S"], 128 + signal.SIGTERM, ("S",), False)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert "SIGTERM" in err


# -- robot-program --------------------------------------------------------------------------

_PROGRAM = ["robot-program", str(BW / "domain.pddl"), str(BW / "p01.pddl"), str(BW / "p01.plan")]

ROBOT_PROGRAM = [
    ("output-unwritable", ["-o", f"{UNWRITABLE}/robot.py"], 2, (f"{UNWRITABLE}/robot.py",)),
    ("output-under-a-file", ["-o", "afile/robot.py"], 2, ("afile/robot.py",)),
]


@pytest.mark.parametrize(
    ("argv", "code", "absent"), [pytest.param(a, c, p, id=i) for i, a, c, p in ROBOT_PROGRAM]
)
def test_robot_program_refuses(argv: list[str], code: int, absent: tuple[str, ...]) -> None:
    """An output file that cannot be written is bad input, found before translating."""
    _check([*_PROGRAM, *argv], code, absent, False)


# -- report ---------------------------------------------------------------------------------

_RECORD = '{"key": "k", "domain": "blocksworld-new", "n": 3, "method": "fd", "index": 0'

REPORT = [
    ("time-nan", _RECORD + ', "time_total_s": NaN}\n', "time_total_s"),
    ("time-infinity", _RECORD + ', "time_total_s": Infinity}\n', "time_total_s"),
    ("time-text", _RECORD + ', "time_total_s": "fast"}\n', "time_total_s"),
    ("n-text", _RECORD.replace('"n": 3', '"n": "three"') + "}\n", "'n'"),
    ("n-null", _RECORD.replace('"n": 3', '"n": null') + "}\n", "'n'"),
    ("index-float", _RECORD.replace('"index": 0', '"index": 0.5') + "}\n", "index"),
]


@pytest.mark.parametrize(("line", "field"), [pytest.param(t, f, id=i) for i, t, f in REPORT])
def test_report_refuses(line: str, field: str) -> None:
    """A record whose numbers are not numbers is named by line and field, and no report."""
    Path("run").mkdir()
    Path("run/results.jsonl").write_text(_RECORD + "}\n" + line)
    err = _check(["report", "run"], 2, ("run/report",), False)
    assert "line 2" in err and field in err


# -- llm ------------------------------------------------------------------------------------

_UNREACHABLE = ["--llm", "openai:m", "--llm-base-url", "http://127.0.0.1:9/v1"]

LLM = [
    ("n-huge", ["complete", "--raw", "x", "-n", "100000000", "--cache-mode", "off"], 2, (), True),
    ("n-zero", ["complete", "--raw", "x", "-n", "0", "--cache-mode", "off"], 2, (), True),
    ("max-tokens-huge", ["complete", "x", "--max-tokens", "1000000000"], 2, (), True),
    ("max-tokens-zero", ["complete", "x", "--max-tokens", "0"], 2, (), True),
    (
        "cache-folder-missing",
        ["complete", "x", "--cache", "MISSING/c.sqlite3"],
        2,
        ("MISSING",),
        False,
    ),
]


@pytest.mark.parametrize(
    ("argv", "code", "absent", "usage"),
    [pytest.param(a, c, p, u, id=i) for i, a, c, p, u in LLM],
)
def test_llm_refuses(argv: list[str], code: int, absent: tuple[str, ...], usage: bool) -> None:
    """Sample counts and token limits are bounded; a mistyped cache folder is not made."""
    _check(["llm", *argv, *_UNREACHABLE], code, absent, usage)


def test_llm_cache_stats_on_a_damaged_file_leaves_nothing(tmp_path: Path) -> None:
    """Stats on a damaged cache says so (exit 3, a tool's failure) and makes no -wal or -shm."""
    from nsplan.llm import LLMCache

    LLMCache("c.sqlite3").close()
    data = bytearray(Path("c.sqlite3").read_bytes())
    data[100:200] = bytes(100)  # the schema page is overwritten
    Path("c.sqlite3").write_bytes(bytes(data))
    _check(["llm", "cache", "stats", "--cache", "c.sqlite3"], 3, ("c.sqlite3-wal",), False)
    assert sorted(p.name for p in tmp_path.glob("c.sqlite3*")) == ["c.sqlite3"]


# -- policy ---------------------------------------------------------------------------------

_SMALL = ["--domains", "blocksworld-new", "--problems", "0", "--sizes", "3"]

POLICY = [
    ("hours-nan", ["train", "--out", "P", "--hours", "nan"], 2, ("P",), True),
    ("hours-negative", ["train", "--out", "P", "--hours", "-1"], 2, ("P",), True),
    ("lr-nan", ["train", "--out", "P", "--lr", "nan"], 2, ("P",), True),
    ("lr-zero", ["train", "--out", "P", "--lr", "0"], 2, ("P",), True),
    ("jobs-zero", ["data", "--out", "e.jsonl", "--jobs", "0", *_SMALL], 2, ("e.jsonl",), True),
    ("jobs-negative", ["data", "--out", "e.jsonl", "--jobs", "-2", *_SMALL], 2, ("e.jsonl",), True),
    (
        "secondary-negative",
        ["data", "--out", "e.jsonl", "--secondary", "-1", *_SMALL],
        2,
        ("e.jsonl",),
        True,
    ),
    (
        "data-out-unwritable",
        ["data", "--out", f"{UNWRITABLE}/e.jsonl", "--secondary", "0", *_SMALL],
        2,
        (f"{UNWRITABLE}/e.jsonl",),
        False,
    ),
]


@pytest.mark.parametrize(
    ("argv", "code", "absent", "usage"),
    [pytest.param(a, c, p, u, id=i) for i, a, c, p, u in POLICY],
)
def test_policy_refuses(argv: list[str], code: int, absent: tuple[str, ...], usage: bool) -> None:
    """Budgets, rates, job counts and output files are checked before any example is made."""
    _check(["policy", *argv], code, absent, usage)


# -- bench ----------------------------------------------------------------------------------

_BENCH = ["bench", "--domains", "blocksworld-new", "--problems", "1", "--out", "R", "--no-progress"]

BENCH = [
    ("no-size-fits", ["--n", "1", "--methods", "fd"]),
    ("scheduler-not-an-address", ["--n", "3", "--methods", "fd", "--scheduler", "notanaddress"]),
    ("scheduler-no-port", ["--n", "3", "--methods", "fd", "--scheduler", "tcp://localhost"]),
    ("cache-a-folder", ["--n", "3", "--methods", "cot", "--cache", "adir"]),
    ("cache-garbage", ["--n", "3", "--methods", "cot", "--cache", "garbage.sqlite3"]),
    ("cache-folder-missing", ["--n", "3", "--methods", "cot", "--cache", "MISSING/c.sqlite3"]),
    ("fd-alias-unknown", ["--n", "3", "--methods", "fd:alias=nosuch"]),
]


@pytest.mark.parametrize("argv", [pytest.param(a, id=i) for i, a in BENCH])
def test_bench_refuses(argv: list[str]) -> None:
    """A sweep that could only make failed records is refused before its run folder exists."""
    _check([*_BENCH, *argv], 2, ("R", "MISSING"), False)
