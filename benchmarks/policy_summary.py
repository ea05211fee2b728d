"""The Markdown tables of ``bench_policy.py``'s results files (its ``--summary``).

Apart from the runs because reading records needs none of the model or planner code: one
function per table (selection, sub-problems, whole problems), each saying whether it holds
rows without a content hash or time-outs, so the driver adds the notes once.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_UNCHECKED = (
    "\n`*`: rows without a content hash, recorded before the held-out selection: they may "
    "repeat a problem or be one the adapter was trained on."
)
_LATE = "\n`t/o`: runs stopped by the time limit (`--time-limit`), counted as failures."


@dataclass(frozen=True, slots=True)
class _Table:
    """One table's lines, and whether the notes under the tables apply to it."""

    lines: tuple[str, ...]
    unchecked: bool = False
    late: bool = False


def _distinct(rows: list[dict[str, Any]], field: str) -> tuple[list[dict[str, Any]], bool]:
    """Keep one row per content hash; tell whether some rows carry none (older files)."""
    seen: set[str] = set()
    out = []
    unchecked = False
    for r in rows:
        digest = r.get(field)
        if digest is None:
            unchecked = True
            digest = f"unchecked:{r['key']}"
        if digest not in seen:
            seen.add(digest)
            out.append(r)
    return out, unchecked


def _recheck(rows: list[dict[str, Any]], trained: frozenset[str]) -> list[dict[str, Any]]:
    """Hash the problems of rows recorded without a hash; drop those the adapter saw.

    Only whole problems: a sub-problem row's hash needs its problem's sub-problems (and the
    adapter's), which takes minutes.
    """
    from nsplan.model import problem_hash
    from nsplan.policy.data import load_generated

    out = []
    for r in rows:
        if r["level"] == "problem" and "problem_hash" not in r:
            digest = problem_hash(load_generated(r["domain"], r["n"], 0, r["index"]))
            if digest in trained:
                continue
            r = {**r, "problem_hash": digest}
        out.append(r)
    return out


def _selection_table(selection: dict[tuple[str, int, int], dict[str, Any]]) -> _Table:
    """Say per domain and size how many held-out problems were wanted and found."""
    if not selection:
        return _Table(())
    lines = [
        "| domain | n | held-out problems wanted | distinct held-out found |",
        "|---|---|---|---|",
    ]
    for (domain, n, _), r in sorted(selection.items()):
        lines.append(
            f"| {domain} | {n} | {r['wanted']} | {r['found']} "
            f"(first {r['scanned']} indices of seed 0) |"
        )
    return _Table(tuple(lines))


def _sub_table(rows: list[dict[str, Any]]) -> _Table:
    """Tabulate the sub-problem rows per config, domain and size, distinct by sub-problem."""
    sub: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["level"] == "sub":
            sub[(_sub_config(r), r["domain"], r["n"])].append(r)
    if not sub:
        return _Table(())
    lines = [
        "| config | domain | n | sub-problems | applicable share | tree holds a "
        "solution | pure MCTS success |",
        "|---|---|---|---|---|---|---|",
    ]
    any_unchecked = False
    for (config, domain, n), all_rs in sorted(sub.items()):
        rs, unchecked = _distinct(all_rs, "sub_hash")
        any_unchecked |= unchecked
        mark = "*" if unchecked else ""
        checked = sum(r["checked"] for r in rs)
        accepted = sum(r["applicable_share"] * r["checked"] for r in rs)
        share = f"{accepted / checked:.2f} ({round(accepted)}/{checked})" if checked else "-"
        trees = sum(r["tree_solution"] for r in rs)
        pure = sum(r["pure"] for r in rs)
        lines.append(
            f"| {config} | {domain} | {n} | {len(rs)}{mark} | {share} | "
            f"{trees}/{len(rs)} | {pure}/{len(rs)} |"
        )
    return _Table(tuple(lines), unchecked=any_unchecked)


def _sub_config(row: dict[str, Any]) -> str:
    """Name a sub row's configuration with the decomposer that made its sub-problems."""
    mode = row.get("subgoals", "agenda")
    return row["config"] if mode == "agenda" else f"{row['config']} ({mode})"


#: Witness-length columns of the sub-problem table by length (the last one is open-ended).
_WITNESS = (1, 2, 3, 4, 5, 8)


def _witness_table(rows: list[dict[str, Any]]) -> _Table:
    """Tabulate pure MCTS success on sub-problems by the length of their shortest plan."""
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["level"] == "sub":
            by[_sub_config(r)].append(r)
    if not by:
        return _Table(())
    heads = [f"{lo}-{hi - 1}" if hi - lo > 1 else str(lo) for lo, hi in zip(_WITNESS, _WITNESS[1:])]
    lines = [
        "| config \\ witness steps | " + " | ".join(heads) + f" | {_WITNESS[-1]}+ | <= 4 |",
        "|---|" + "---|" * (len(heads) + 2),
    ]
    for config, all_rs in sorted(by.items()):
        rs, _ = _distinct(all_rs, "sub_hash")
        bounds = [*_WITNESS, 10**9]
        cells = []
        for lo, hi in zip(bounds, bounds[1:]):
            cell = [r for r in rs if lo <= r["witness_length"] < hi]
            cells.append(f"{sum(r['pure'] for r in cell)}/{len(cell)}" if cell else "-")
        short = [r for r in rs if r["witness_length"] <= 4]
        cells.append(f"{sum(r['pure'] for r in short)}/{len(short)}")
        lines.append(f"| {config} | " + " | ".join(cells) + " |")
    return _Table(tuple(lines))


def _problem_row(
    key: tuple[str, str, str],
    by_n: dict[int, list[dict[str, Any]]],
    sizes: list[int],
    none_found: set[tuple[str, int]],
) -> _Table:
    """Give one (config, method, domain) its cell per size and its total, as a one-line table.

    A size with no rows is ``0/0`` when the selection found no held-out problem there, so an
    empty size reads differently from one that was not run (``-``).
    """
    config, method, domain = key
    cells = []
    wins = total = 0
    marked = any_late = False
    for n in sizes:
        rs, unchecked = _distinct(by_n.get(n, []), "problem_hash")
        marked |= unchecked
        if not rs:
            cells.append("0/0" if (domain, n) in none_found else "-")
            continue
        won = sum(bool(r["pure"]) for r in rs)
        wins, total = wins + won, total + len(rs)
        late = sum(r.get("status") == "timeout" for r in rs)
        any_late |= bool(late)
        cells.append(
            f"{won}/{len(rs)}{'*' if unchecked else ''}" + (f" ({late} t/o)" if late else "")
        )
    line = (
        f"| {config} | {method} | {domain} | "
        + " | ".join(cells)
        + f" | {wins}/{total}{'*' if marked else ''} |"
    )
    return _Table((line,), unchecked=marked, late=any_late)


def _problem_table(rows: list[dict[str, Any]], none_found: set[tuple[str, int]]) -> _Table:
    """Tabulate whole-problem success per config, method and domain, one column per size."""
    prob: dict[tuple[str, str, str], dict[int, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for r in rows:
        if r["level"] == "problem":
            prob[(r["config"], r["method"], r["domain"])][r["n"]].append(r)
    if not prob:
        return _Table(())
    sizes = sorted({n for v in prob.values() for n in v})
    lines = [
        "| config | method | domain | " + " | ".join(f"n={n}" for n in sizes) + " | all |",
        "|---|---|---|" + "---|" * (len(sizes) + 1),
    ]
    unchecked = late = False
    for key, by_n in sorted(prob.items()):
        row = _problem_row(key, by_n, sizes, none_found)
        lines.extend(row.lines)
        unchecked |= row.unchecked
        late |= row.late
    return _Table(tuple(lines), unchecked=unchecked, late=late)


def summary(
    paths: list[Path], parts: int | None = None, trained: frozenset[str] | None = None
) -> str:
    """Return the Markdown tables of results files (sub-problems ``part < parts`` only).

    Each cell counts distinct problems (by content hash), so a problem generated twice or
    run twice counts once. ``trained``: re-read problem rows recorded without a hash, and
    leave out those whose problem is in it (``--recheck``).
    """
    rows = [
        json.loads(line) for path in paths for line in path.read_text().splitlines() if line.strip()
    ]
    if trained is not None:
        rows = _recheck(rows, trained)
    if parts is not None:
        rows = [r for r in rows if r["level"] != "sub" or r["part"] < parts]
    selection = {(r["domain"], r["n"], r["wanted"]): r for r in rows if r["level"] == "selection"}
    none_found = {(d, n) for (d, n, _), r in selection.items() if r["found"] == 0}
    tables = (
        _selection_table(selection),
        _sub_table(rows),
        _witness_table(rows),
        _problem_table(rows, none_found),
    )
    out: list[str] = []
    for table in tables:
        if table.lines:
            if out:
                out.append("")
            out.extend(table.lines)
    if any(t.late for t in tables):
        out.append(_LATE)
    if any(t.unchecked for t in tables):
        out.append(_UNCHECKED)
    return "\n".join(out)
