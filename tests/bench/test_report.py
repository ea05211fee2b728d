"""Reports are computed from the records alone and match hand-computed aggregates."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.bench import aggregate, read_records, time_ratios, write_report
from nsplan.errors import InputError

FIXTURE = Path(__file__).parent.parent / "data" / "bench" / "results.jsonl"


def _cells() -> dict[tuple[int, str], object]:
    return {(c.n, c.method): c for c in aggregate(read_records(FIXTURE))}


def test_success_rates_and_times_match_hand_computed() -> None:
    """n=2 cot: 1 of 2 succeeded; its timed-out run is left out of the time (1.5 s)."""
    cells = _cells()
    cot = cells[(2, "cot")]
    assert cot.runs == 2 and cot.successes == 1  # type: ignore[attr-defined]
    assert cot.success_rate == 0.5  # type: ignore[attr-defined]
    assert cot.timeouts == 1 and cot.finished == 1  # type: ignore[attr-defined]
    assert cot.median_time_s == 1.5 and cot.mean_time_s == 1.5  # type: ignore[attr-defined]
    assert cells[(3, "fd")].success_rate == 0.0  # type: ignore[attr-defined]
    # fd n=3 only timed out: no planning time at all rather than its 120 s limit.
    assert cells[(3, "fd")].median_time_s is None  # type: ignore[attr-defined]
    assert cells[(2, "fd")].median_time_s == 3.0  # type: ignore[attr-defined]


def test_old_records_of_model_methods_split_pure_and_assisted() -> None:
    """Records without ``plans_with_model`` are judged by method name: cot plans with the
    model (its success with ``pure_success`` true is pure), fd and symbolic do not."""
    cells = _cells()
    cot = cells[(2, "cot")]
    assert cot.plans_with_model and cot.pure_successes == 1  # type: ignore[attr-defined]
    assert cot.assisted_successes == 0  # type: ignore[attr-defined]
    assert not cells[(2, "symbolic")].plans_with_model  # type: ignore[attr-defined]


def test_length_over_optimal_uses_the_runs_optimal_plans() -> None:
    """symbolic n=2: lengths 6 and 6 over optima 5 and 6 -> ratios 1.2, 1.0 -> median 1.1."""
    cells = _cells()
    assert cells[(2, "symbolic")].median_length_ratio == pytest.approx(1.1)  # type: ignore[attr-defined]
    assert cells[(2, "cot")].median_length_ratio == pytest.approx(9 / 6)  # type: ignore[attr-defined]
    # No optimum known at n = 3 (fd timed out): no ratio rather than a made-up one.
    assert cells[(3, "symbolic")].median_length_ratio is None  # type: ignore[attr-defined]


def test_tokens_per_problem_and_time_ratios() -> None:
    """cot n=2 used (150 + 150) / 2 tokens; a time ratio is the mean over n of median ratios."""
    cells = _cells()
    assert cells[(2, "cot")].tokens_per_problem == 150.0  # type: ignore[attr-defined]
    ratios = time_ratios(aggregate(read_records(FIXTURE)))
    # symbolic: n=2 median 2.0 / cot 1.5; n=3 8.0 / 2.0 = 4.0 -> mean (4/3 + 4) / 2
    assert ratios["gripper-new"]["symbolic"] == pytest.approx((4 / 3 + 4.0) / 2)
    # fd: n=2 3.0 / 1.5 = 2.0; n=3 timed out, no time -> 2.0
    assert ratios["gripper-new"]["fd"] == pytest.approx(2.0)


def test_write_report_makes_figure_and_tables(tmp_path: Path) -> None:
    """The report folder gets table.md, table.csv, figure.png and figure.svg."""
    paths = write_report(read_records(FIXTURE), tmp_path / "rep")
    names = sorted(p.name for p in paths)
    assert names == ["figure.png", "figure.svg", "table.csv", "table.md"]
    assert (tmp_path / "rep" / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "rep" / "table.md").read_text()
    assert (
        "| gripper-new | 2 | cot | 2 | - | 50% (1/2) | 50% (1/2) | 0% (0/2) | 1 | 1.500 |" in table
    )
    assert "| gripper-new | 2 | fd | 2 | - | 100% (2/2) | - | - | 0 | 3.000 |" in table
    assert "symbolic | 2.67x" in table
    csv = (tmp_path / "rep" / "table.csv").read_text().splitlines()
    assert csv[0].startswith("domain,n,method,runs,distinct_problems,successes,success_rate")
    assert len(csv) == 1 + 6


def test_report_is_deterministic(tmp_path: Path) -> None:
    """The same records give byte-identical tables and SVG."""
    write_report(read_records(FIXTURE), tmp_path / "a")
    write_report(read_records(FIXTURE), tmp_path / "b")
    for name in ("table.md", "table.csv", "figure.svg"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_missing_or_garbage_records_are_input_errors(tmp_path: Path) -> None:
    """A missing file or a line that is not a record is a clear InputError."""
    with pytest.raises(InputError, match="no such records file"):
        read_records(tmp_path / "nope.jsonl")
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(b'{"key": "a"}\n\x00\xffgarbage\n')
    with pytest.raises(InputError, match="line 2"):
        read_records(bad)
    with pytest.raises(InputError):
        write_report([], tmp_path / "empty")
