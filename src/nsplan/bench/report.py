"""Figures and tables from a run's records alone (RUNDIR/results.jsonl); nothing is rerun.

Aggregates per (domain, n, method) cell:

* success rate: validated successes over the cell's records (a timeout or a crash counts as
  a failure; it is a record like any other). For the methods whose actions are meant to come
  from the model (CoT, MCTS; the record's ``plans_with_model``), success is split as the
  paper counts it: *pure* (every action from the model: no symbolic fallback, no re-split
  subgoal) and *assisted* (validated, but some actions came from a symbolic planner). The
  figure draws pure success for those methods, and their assisted-inclusive success only as
  a separate dashed line named in the legend;
* distinct problems: how many different problems (by ``problem_hash``, the content of init
  and goal) the cell's runs planned; a small generator size repeats problems;
* median and mean time: ``time_total_s`` over the runs that *finished* (ended with a plan or
  the planner's own verdict before their limit); timed-out and crashed runs are counted in
  their own column, never drawn at their limit as if it were a planning time;
* median plan length over optimal: successful plans' length divided by the optimal length of
  that problem, known when some method of the run solved it optimally (status
  ``solved-optimal``, e.g. ``fd`` with ``seq-opt-fdss-1``); empty when no optimum is known;
* tokens per problem: mean prompt + completion tokens (records without model use count 0).

The time ratios are the paper's (Sec. V-B): per domain, the mean over sizes n of
(median time of the method) / (median time of the CoT planner), for sizes where both have
finished runs.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import InputError

__all__ = ["Cell", "aggregate", "time_ratios", "write_report"]

BASELINE = "cot"
#: Methods that plan with the model, for records made before ``plans_with_model`` existed.
_MODEL_PLANNERS_OF_OLD_RECORDS = ("cot", "mcts", "mcts-nodecomp")
#: Failure stages and statuses of runs that did not finish by themselves.
_UNFINISHED_STAGES = ("timeout", "worker", "error")
_UNFINISHED_STATUSES = ("timeout", "error", "out-of-memory")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")


@dataclass(frozen=True, slots=True)
class Cell:
    """The aggregates of one (domain, n, method)."""

    domain: str
    n: int
    method: str
    runs: int
    successes: int
    median_time_s: float | None
    mean_time_s: float | None
    median_length_ratio: float | None
    tokens_per_problem: float
    plans_with_model: bool = False
    pure_successes: int = 0
    assisted_successes: int = 0
    distinct_problems: int | None = None
    finished: int = 0
    timeouts: int = 0

    @property
    def success_rate(self) -> float:
        """Return the share of validated successes (pure and assisted)."""
        return self.successes / self.runs if self.runs else 0.0

    @property
    def pure_rate(self) -> float:
        """Return the share of pure successes (meaningful when ``plans_with_model``)."""
        return self.pure_successes / self.runs if self.runs else 0.0

    @property
    def headline_rate(self) -> float:
        """Return what the figure draws: pure success for a model planner, else success."""
        return self.pure_rate if self.plans_with_model else self.success_rate

    def to_record(self) -> dict[str, Any]:
        """Return the row written to the CSV table."""
        model = self.plans_with_model
        return {
            "domain": self.domain,
            "n": self.n,
            "method": self.method,
            "runs": self.runs,
            "distinct_problems": self.distinct_problems,
            "successes": self.successes,
            "success_rate": round(self.success_rate, 4),
            "plans_with_model": model,
            "pure_successes": self.pure_successes if model else None,
            "pure_success_rate": round(self.pure_rate, 4) if model else None,
            "assisted_successes": self.assisted_successes if model else None,
            "finished": self.finished,
            "timeouts": self.timeouts,
            "median_time_s": _round(self.median_time_s),
            "mean_time_s": _round(self.mean_time_s),
            "median_length_over_optimal": _round(self.median_length_ratio),
            "tokens_per_problem": round(self.tokens_per_problem, 1),
        }


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 4)


def _problem_id(r: dict[str, Any]) -> tuple[str, int, int, int]:
    return (str(r["domain"]), int(r["n"]), int(r.get("seed", 0)), int(r["index"]))


def _number(r: dict[str, Any], key: str) -> float | None:
    value = r.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _plans_with_model(r: dict[str, Any]) -> bool:
    flag = r.get("plans_with_model")
    if flag is None:
        name = r.get("method_name") or str(r.get("method", "")).partition(":")[0]
        return str(name) in _MODEL_PLANNERS_OF_OLD_RECORDS
    return bool(flag)


def _finished(r: dict[str, Any]) -> bool:
    return (
        r.get("status") not in _UNFINISHED_STATUSES
        and r.get("failure_stage") not in _UNFINISHED_STAGES
    )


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
        done = [r for r in rs if _finished(r)]
        times = [t for t in (_number(r, "time_total_s") for r in done) if t is not None]
        ratios = [
            int(r["plan_length"]) / optimum[_problem_id(r)]
            for r in rs
            if r.get("success") and r.get("plan_length") is not None and optimum.get(_problem_id(r))
        ]
        tokens = [
            (_number(r, "prompt_tokens") or 0.0) + (_number(r, "completion_tokens") or 0.0)
            for r in rs
        ]
        hashes = [r.get("problem_hash") for r in rs]
        successes = sum(1 for r in rs if r.get("success") is True)
        pure = sum(1 for r in rs if r.get("success") is True and r.get("pure_success") is True)
        result.append(
            Cell(
                domain,
                n,
                method,
                len(rs),
                successes,
                statistics.median(times) if times else None,
                statistics.fmean(times) if times else None,
                statistics.median(ratios) if ratios else None,
                statistics.fmean(tokens),
                plans_with_model=any(_plans_with_model(r) for r in rs),
                pure_successes=pure,
                assisted_successes=successes - pure,
                distinct_problems=len(set(hashes)) if all(hashes) else None,
                finished=len(done),
                timeouts=sum(
                    1
                    for r in rs
                    if r.get("status") == "timeout" or r.get("failure_stage") == "timeout"
                ),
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
        if c.method != baseline and b and c.median_time_s is not None:
            acc[c.domain][c.method].append(c.median_time_s / b)
    return {
        d: {m: statistics.fmean(v) for m, v in sorted(ms.items())} for d, ms in sorted(acc.items())
    }


def _pct(count: int, runs: int) -> str:
    return f"{100 * count / runs:.0f}% ({count}/{runs})" if runs else "-"


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _markdown(cells: Sequence[Cell], ratios: dict[str, dict[str, float]]) -> str:
    lines = [
        "Success is validated by nsplan. For the methods that plan with the model (CoT, MCTS),"
        " *pure* counts plans whose every action came from the model and *assisted* those"
        " where a symbolic planner supplied some (a fallback or a re-split subgoal); the"
        " figure draws pure success for them. Times are over the runs that finished before"
        " their limit.",
        "",
        "| domain | n | method | runs | distinct problems | success | pure | assisted "
        "| timeouts | median time (s) | mean time (s) | median length / optimal "
        "| tokens / problem |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in cells:
        ratio = "-" if c.median_length_ratio is None else f"{c.median_length_ratio:.2f}"
        distinct = "-" if c.distinct_problems is None else str(c.distinct_problems)
        pure = _pct(c.pure_successes, c.runs) if c.plans_with_model else "-"
        assisted = _pct(c.assisted_successes, c.runs) if c.plans_with_model else "-"
        lines.append(
            f"| {c.domain} | {c.n} | {c.method} | {c.runs} | {distinct} "
            f"| {_pct(c.successes, c.runs)} | {pure} | {assisted} | {c.timeouts} "
            f"| {_seconds(c.median_time_s)} | {_seconds(c.mean_time_s)} | {ratio} "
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

    plt.rcParams["svg.hashsalt"] = "nsplan"  # stable ids: the same records, the same SVG
    domains = sorted({c.domain for c in cells})
    fig, axes = plt.subplots(
        2, len(domains), figsize=(4.2 * len(domains), 6.6), squeeze=False, sharex="col"
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for col, domain in enumerate(domains):
        _panel(cells, domain, axes[0][col], axes[1][col], colours)
    handles: dict[str, Any] = {}
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    fig.tight_layout()
    legend = fig.legend(
        list(handles.values()),
        list(handles),
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=max(1, min(len(handles), 3 if len(domains) > 1 else 1)),
        frameon=False,
        fontsize="small",
        title="success: validated plans; (pure): every action from the model\n"
        "time: median of the runs that finished before their limit (timeouts: see the table)",
        title_fontsize="x-small",
    )
    paths = [out / "figure.png", out / "figure.svg"]
    # "tight" grows the canvas to hold the legend below the panels, whatever its size.
    tight: dict[str, Any] = {"bbox_inches": "tight", "bbox_extra_artists": [legend]}
    fig.savefig(paths[0], dpi=110, metadata={"Software": None}, **tight)
    fig.savefig(paths[1], metadata={"Date": None, "Creator": None}, **tight)
    plt.close(fig)
    return paths


def _panel(cells: Sequence[Cell], domain: str, top: Any, bottom: Any, colours: list[str]) -> None:
    """Draw one domain's column: success rates above, median planning times below."""
    methods = list(dict.fromkeys(c.method for c in cells))
    model_methods = {c.method for c in cells if c.plans_with_model}
    assisted_methods = {c.method for c in cells if c.plans_with_model and c.assisted_successes}
    sizes = sorted({c.n for c in cells if c.domain == domain})
    # Lines at the same value stay apart: each method is shifted a little along x and has
    # its own marker.
    width = 0.5 if len(sizes) < 2 else 0.3 * min(b - a for a, b in zip(sizes, sizes[1:]))
    for k, method in enumerate(methods):
        cs = sorted(
            (c for c in cells if c.domain == domain and c.method == method), key=lambda c: c.n
        )
        if not cs:
            continue
        dx = (k - (len(methods) - 1) / 2) * width / max(len(methods), 1)
        style = {
            "marker": _MARKERS[k % len(_MARKERS)],
            "color": colours[k % len(colours)],
            "markersize": 5,
        }
        xs = [c.n + dx for c in cs]
        label = f"{method} (pure)" if method in model_methods else method
        top.plot(xs, [100 * c.headline_rate for c in cs], label=label, **style)
        if method in assisted_methods:
            top.plot(
                xs,
                [100 * c.success_rate for c in cs],
                linestyle="--",
                alpha=0.6,
                label=f"{method} (incl. assisted by a symbolic planner)",
                **style,
            )
        timed = [(x, c.median_time_s) for x, c in zip(xs, cs) if c.median_time_s is not None]
        if timed:
            times = [max(t, 1e-3) for _, t in timed]
            bottom.plot([x for x, _ in timed], times, label=label, **style)
    top.set_title(domain)
    top.set_ylim(-5, 105)
    top.set_ylabel("success rate (%)")
    bottom.set_yscale("log")
    bottom.set_ylabel("planning time (s), median")
    bottom.set_xlabel("n")
    bottom.set_xticks(sizes)
    if len(sizes) == 1:
        bottom.set_xlim(sizes[0] - 0.6, sizes[0] + 0.6)
    top.grid(alpha=0.3)
    bottom.grid(alpha=0.3, which="both")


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
