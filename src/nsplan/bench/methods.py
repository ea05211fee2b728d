"""Method specs of a sweep: ``name[:key=value,...]``, e.g. ``mcts:ns=3`` or ``fd:alias=lama-first``.

A spec names one entry of the pipeline's method registry (``nsplan.pipeline.make_method``)
and its parameters. Its *label* is the canonical text (parameters sorted, names with
hyphens), used as the method's name in records, tables and figures, so ``mcts:ns=3``,
``mcts: ns=3`` are one method, and ``max_depth=1`` is ``max-depth=1``. A label names only
what differs from the registry's defaults (the paper's configuration for the model
methods); records carry every resolved parameter as well.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.pipeline.methods import ResolvedMethod
    from nsplan.planners import Planner

__all__ = ["MethodSpec", "build_planner", "check_methods", "parse_methods", "resolve"]

_NAME = re.compile(r"[a-z][a-z0-9-]*")
_KEY = re.compile(r"[a-z][a-z0-9_-]*")
_VALUE = re.compile(r"[A-Za-z0-9_.+-]+")


@dataclass(frozen=True, slots=True)
class MethodSpec:
    """A method name and its parameters (sorted by key)."""

    name: str
    params: tuple[tuple[str, str], ...] = ()

    @classmethod
    def parse(cls, text: str) -> MethodSpec:
        """Parse one spec; names and values are checked here, meaning by the registry."""
        text = text.strip()
        name, _, rest = text.partition(":")
        name = name.strip()
        if not _NAME.fullmatch(name):
            raise ConfigError(f"bad method {text!r}: a name like fd, symbolic or mcts:ns=5")
        params: dict[str, str] = {}
        for part in filter(None, (p.strip() for p in rest.split(";" if ";" in rest else ","))):
            key, eq, value = part.partition("=")
            key, value = key.strip(), value.strip()
            if not eq or not _KEY.fullmatch(key) or not _VALUE.fullmatch(value):
                raise ConfigError(f"bad parameter {part!r} in method {text!r}: use key=value")
            key = key.replace("_", "-")
            if key in params:
                raise ConfigError(f"parameter {key!r} given twice in method {text!r}")
            params[key] = value
        return cls(name, tuple(sorted(params.items())))

    @property
    def label(self) -> str:
        """Return the canonical text of this spec."""
        if not self.params:
            return self.name
        return self.name + ":" + ",".join(f"{k}={v}" for k, v in self.params)


def parse_methods(text: str) -> tuple[MethodSpec, ...]:
    """Parse a comma-separated list of specs; parameters of one spec are joined by ``;``.

    ``mcts:ns=3,mcts:ns=4`` is two methods, because a part without ``:`` that looks like
    ``key=value`` continues the previous spec's parameters (``mcts:ns=3,iterations=50``).
    """
    specs: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if "=" in part and ":" not in part and specs:
            specs[-1] += ";" + part if ":" in specs[-1] else ":" + part
        else:
            specs.append(part)
    parsed = tuple(MethodSpec.parse(s.replace(";", ",")) for s in specs)
    seen: set[str] = set()
    for spec in parsed:
        if spec.label in seen:
            raise ConfigError(f"method {spec.label!r} is listed twice")
        seen.add(spec.label)
    if not parsed:
        raise ConfigError("no methods given")
    return parsed


def resolve(spec: MethodSpec) -> ResolvedMethod:
    """Resolve a spec against the pipeline's registry (names, types and ranges checked)."""
    from nsplan.pipeline.methods import resolve_method

    return resolve_method(spec.label)


def check_methods(specs: tuple[MethodSpec, ...]) -> None:
    """Raise ConfigError, before anything runs, for a method, parameter or value not valid."""
    from nsplan.planners.fast_downward import CONFIGS

    for spec in specs:
        resolved = resolve(spec)
        # The registry checks the alias's type only; Fast Downward refuses an unknown one
        # when a run starts, which would make every run of the method a failed record.
        alias = resolved.params.get("alias")
        if alias is not None and alias not in CONFIGS:
            known = ", ".join(sorted(CONFIGS))
            raise ConfigError(
                f"method {spec.label!r}: unknown Fast Downward alias {alias!r}; known: {known}"
            )


def build_planner(
    spec: MethodSpec,
    model: LanguageModel | None,
    seed: int,
    ledger: UsageLedger | None = None,
) -> Planner:
    """Build the planner a spec names through the pipeline's registry; ``ledger`` books calls."""
    from nsplan.pipeline import make_method

    return make_method(resolve(spec), model=model, seed=seed, ledger=ledger)
