"""Which generated problems the domain tests look at: a spread-out sample of the sweep."""

from __future__ import annotations

from collections.abc import Iterable

from nsplan.domains import DOMAINS


def sweep_sample(names: Iterable[str] | None = None, per_n: int = 1) -> list[tuple[str, int, int]]:
    """Pick ``per_n`` problems of every sweep size of the named domains (default: all).

    Indices are spread over 0..29 so that the sample does not only ever see problem 0.
    """
    chosen = list(DOMAINS) if names is None else list(names)
    return [
        (name, n, (7 * n + 11 * k) % 30)
        for name in chosen
        for n in DOMAINS[name].sweep_ns
        for k in range(per_n)
    ]


def sample_id(pick: tuple[str, int, int]) -> str:
    """Name a sampled problem in test ids: ``gripper-new-n05-i012``."""
    name, n, index = pick
    return f"{name}-n{n:02d}-i{index:03d}"
