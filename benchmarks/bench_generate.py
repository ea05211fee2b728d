"""Time the paper sweep: generating all its problems in memory, and writing them to disk.

Run: ``.venv/bin/python benchmarks/bench_generate.py`` (prints the figures README quotes).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from nsplan.domains import PAPER_COUNT, generate_set, paper_domains, write_sweep


def main() -> None:
    """Print per-domain generation times and the time of one full ``write_sweep``."""
    total = 0
    for domain in paper_domains():
        started = time.perf_counter()
        count = sum(len(generate_set(domain, n, PAPER_COUNT)) for n in domain.sweep_ns)
        took = time.perf_counter() - started
        total += count
        print(f"{domain.name:16} {count:4d} problems generated in {took:6.3f} s")
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        sets = write_sweep(Path(tmp))
        took = time.perf_counter() - started
        files = sum(1 for p in Path(tmp).rglob("*") if p.is_file())
    written = sum(len(s.names) for s in sets)
    assert written == total
    print(f"paper sweep: {written} problems, {files} files written in {took:.3f} s")


if __name__ == "__main__":
    main()
