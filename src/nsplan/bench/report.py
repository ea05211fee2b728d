"""Figures and tables from a run's records alone (RUNDIR/results.jsonl); nothing is rerun.

Aggregates per (domain, n, method) cell:

* success rate: validated successes over the cell's records (a timeout or a crash counts as
  a failure; it is a record like any other);
* median and mean time: ``time_total_s`` over all records of the cell, failures included,
  since a method that fails slowly is slow (the paper's planning time includes subgoal
  generation and planning; here it also includes parsing and validation, a few ms);
* median plan length over optimal: successful plans' length divided by the optimal length of
  that problem, known when some method of the run solved it optimally (status
  ``solved-optimal``, e.g. ``fd`` with ``seq-opt-fdss-1``); empty when no optimum is known;
* tokens per problem: mean prompt + completion tokens (records without model use count 0).

The time ratios are the paper's (Sec. V-B): per domain, the mean over sizes n of
(median time of the method) / (median time of the CoT planner), for sizes where both ran.
"""

from __future__ import annotations

import csv
import io
import statistics
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import InputError

__all__ = ["Cell", "aggregate", "time_ratios", "write_report"]

BASELINE = "cot"


@dataclass(frozen=True, slots=True)
class Cell:
    """The aggregates of one (domain, n, method)."""

    domain: str
    n: int
    method: str
    runs: int
    successes: int
    median_time_s: float
    mean_time_s: float
    median_length_ratio: float | None
    tokens_per_problem: float

    @property
    def success_rate(self) -> float:
        """Return the share of validated successes."""
        return self.successes / self.runs if self.runs else 0.0

    def to_record(self) -> dict[str, Any]:
        """Return the row written to the CSV table."""
        return {
            "domain": self.domain,
            "n": self.n,
            "method": self.method,
            "runs": self.runs,
            "successes": self.successes,
            "success_rate": round(self.success_rate, 4),
            "median_time_s": round(self.median_time_s, 4),
            "mean_time_s": round(self.mean_time_s, 4),
            "median_length_over_optimal": None
            if self.median_length_ratio is None
            else round(self.median_length_ratio, 4),
            "tokens_per_problem": round(self.tokens_per_problem, 1),
        }


def _problem_id(r: dict[str, Any]) -> tuple[str, int, int, int]:
    return (str(r["domain"]), int(r["n"]), int(r.get("seed", 0)), int(r["index"]))


def aggregate(records: Iterable[dict[str, Any]]) -> list[Cell]:
    """Aggregate records into cells, sorted by domain, n and method order of appearance."""
    records = list(records)
    optimum: dict[tuple[str, int, int, int], int] = {}
    for r in records:
        opt = r.get("optimal_length")
        if r.get("success") and opt is not None:
            pid = _problem_id(r)
            optimum[pid] = min(int(opt), optimum.get(pid, int(opt)))
    order: dict[str, int] = {}
    cells: dict[tuple[str, int, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        order.setdefault(str(r["method"]), len(order))
        cells[(str(r["domain"]), int(r["n"]), str(r["method"]))].append(r)
    result = []
    for (domain, n, method), rs in cells.items():
        times = [float(r.get("time_total_s") or 0.0) for r in rs]
        ratios = [
            int(r["plan_length"]) / optimum[_problem_id(r)]
            for r in rs
            if r.get("success") and r.get("plan_length") is not None and optimum.get(_problem_id(r))
        ]
        tokens = [
            float((r.get("prompt_tokens") or 0) + (r.get("completion_tokens") or 0)) for r in rs
        ]
        result.append(
            Cell(
                domain,
                n,
                method,
                len(rs),
                sum(1 for r in rs if r.get("success")),
                statistics.median(times),
                statistics.fmean(times),
                statistics.median(ratios) if ratios else None,
                statistics.fmean(tokens),
            )
        )
    result.sort(key=lambda c: (c.domain, c.n, order[c.method]))
    return result


def time_ratios(cells: Sequence[Cell], baseline: str = BASELINE) -> dict[str, dict[str, float]]:
    """Return, per domain and method, the mean over n of median time / baseline's median time."""
    base = {(c.domain, c.n): c.median_time_s for c in cells if c.method == baseline}
    acc: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for c in cells:
        b = base.get((c.domain, c.n))
        if c.method != baseline and b:
            acc[c.domain][c.method].append(c.median_time_s / b)
    return {
        d: {m: statistics.fmean(v) for m, v in sorted(ms.items())} for d, ms in sorted(acc.items())
    }


def _markdown(cells: Sequence[Cell], ratios: dict[str, dict[str, float]]) -> str:
    lines = [
        "| domain | n | method | runs | success | median time (s) | mean time (s) "
        "| median length / optimal | tokens / problem |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in cells:
        ratio = "-" if c.median_length_ratio is None else f"{c.median_length_ratio:.2f}"
        lines.append(
            f"| {c.domain} | {c.n} | {c.method} | {c.runs} | {100 * c.success_rate:.0f}% "
            f"| {c.median_time_s:.3f} | {c.mean_time_s:.3f} | {ratio} "
            f"| {c.tokens_per_problem:.0f} |"
        )
    if ratios:
        lines += ["", f"Time over the {BASELINE} planner (mean over n of median ratios):", ""]
        lines += ["| domain | method | time / cot |", "| --- | --- | --- |"]
        for domain, methods in ratios.items():
            lines += [f"| {domain} | {m} | {r:.2f}x |" for m, r in methods.items()]
    return "\n".join(lines) + "\n"


def _csv(cells: Sequence[Cell]) -> str:
    buf = io.StringIO()
    rows = [c.to_record() for c in cells]
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _figure(cells: Sequence[Cell], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    plt.rcParams["svg.hashsalt"] = "nsplan"  # stable ids: the same records, the same SVG
    domains = sorted({c.domain for c in cells})
    methods = list(dict.fromkeys(c.method for c in cells))
    fig, axes = plt.subplots(
        2, len(domains), figsize=(4.2 * len(domains), 6.4), squeeze=False, sharex="col"
    )
    for col, domain in enumerate(domains):
        top, bottom = axes[0][col], axes[1][col]
        for method in methods:
            cs = sorted(
                (c for c in cells if c.domain == domain and c.method == method), key=lambda c: c.n
            )
            if not cs:
                continue
            ns = [c.n for c in cs]
            top.plot(ns, [100 * c.success_rate for c in cs], marker="o", label=method)
            bottom.plot(ns, [max(c.median_time_s, 1e-3) for c in cs], marker="o", label=method)
        top.set_title(domain)
        top.set_ylim(-5, 105)
        top.set_ylabel("success rate (%)")
        bottom.set_yscale("log")
        bottom.set_ylabel("planning time (s, median)")
        bottom.set_xlabel("n")
        bottom.xaxis.set_major_locator(MaxNLocator(integer=True))
        top.grid(alpha=0.3)
        bottom.grid(alpha=0.3, which="both")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 8), frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    paths = [out / "figure.png", out / "figure.svg"]
    fig.savefig(paths[0], dpi=110, metadata={"Software": None})
    fig.savefig(paths[1], metadata={"Date": None, "Creator": None})
    plt.close(fig)
    return paths


def write_report(records: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """Write figure.png/svg, table.md, table.csv and ratios into ``out``; return the paths."""
    if not records:
        raise InputError("no records to report on")
    cells = aggregate(records)
    ratios = time_ratios(cells)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create report directory {out}: {exc.strerror}") from exc
    (out / "table.md").write_text(_markdown(cells, ratios), "utf-8")
    (out / "table.csv").write_text(_csv(cells), "utf-8")
    return [out / "table.md", out / "table.csv", *_figure(cells, out)]
