"""The methods of a sweep: ``name[:key=value,...]`` specs, e.g. ``mcts:ns=3,fd:alias=lama-first``.

Each spec is resolved once, here, by the pipeline's registry (``nsplan.pipeline.methods``):
names, types, ranges and Fast Downward aliases are checked before anything runs, and the
resolved method is what every work item carries to its worker. Its *label* (the canonical
text, ``ResolvedMethod.label``) names the method in records, tables and figures.
"""

from __future__ import annotations

import re

from nsplan.errors import ConfigError
from nsplan.pipeline.methods import resolve_method
from nsplan.pipeline.spec import ResolvedMethod

__all__ = ["parse_methods"]

#: What a parameter value of a sweep may hold: a label is part of every record key.
_VALUE = re.compile(r"[A-Za-z0-9_.+-]+")


def parse_methods(text: str) -> tuple[ResolvedMethod, ...]:
    """Resolve a comma-separated list of specs; parameters of one spec may be joined by ``;``.

    ``mcts:ns=3,mcts:ns=4`` is two methods, because a part without ``:`` that looks like
    ``key=value`` continues the previous spec's parameters (``mcts:ns=3,iterations=50``).
    """
    specs: list[str] = []
    for part in (p.strip() for p in text.replace(";", ",").split(",")):
        if not part:
            continue
        if "=" in part and ":" not in part and specs:
            specs[-1] += "," + part if ":" in specs[-1] else ":" + part
        else:
            specs.append(part)
    methods = tuple(resolve_method(s) for s in specs)
    seen: set[str] = set()
    for method in methods:
        bad = [f"{k}={v}" for k, v in method.raw if not _VALUE.fullmatch(v)]
        if bad:
            raise ConfigError(f"bad parameter {bad[0]!r} in method {method.label!r}: use key=value")
        if method.label in seen:
            raise ConfigError(f"method {method.label!r} is listed twice")
        seen.add(method.label)
    if not methods:
        raise ConfigError("no methods given")
    return methods
