"""A method spec, ``name:key=value,...``, parsed once and resolved into a ``ResolvedMethod``.

This is the one reader of method specs: ``nsplan plan --method``, ``nsplan bench --methods``
and ``make_method`` all go through ``parse_method_spec`` and the registry's
``resolve_method`` (``nsplan.pipeline.methods``), and then carry the resolved value: a work
item sends it to its worker as a record, which is rebuilt without reading the spec again.

A method's *label* is its canonical text (parameters sorted, keys with hyphens, values as
written), used as its name in records, tables and figures: ``mcts: ns=3`` and ``mcts:ns=3``
are one method, and ``max_depth=1`` is ``max-depth=1``. A label names only what was given;
``params`` holds every parameter with its value, defaults included, so a record says
exactly what ran.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from nsplan.errors import ConfigError

__all__ = ["Param", "ResolvedMethod", "parse_method_spec", "resolve_params"]

_NAME = re.compile(r"[a-z][a-z0-9-]*")
_KEY = re.compile(r"[a-z][a-z0-9_-]*")


@dataclass(frozen=True, slots=True)
class Param:
    """One parameter of a registered method: its type, default, choices and bounds."""

    kind: type
    default: Any
    choices: tuple[str, ...] = ()
    #: Inclusive bounds of a number (None: unbounded); NaN and infinities are refused.
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True, slots=True)
class ResolvedMethod:
    """A method spec resolved once against the registry: every parameter with its value.

    ``params`` holds every parameter of the method (given or default), so a record says
    exactly what ran; ``given`` holds only those the spec or the overrides named, and
    ``raw`` their text (hyphenated key, value as written), which the ``label`` is made of.
    """

    name: str
    params: Mapping[str, Any]
    given: Mapping[str, Any]
    uses_model: bool
    plans_with_model: bool
    raw: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        """Return the canonical text of the spec: ``name`` or ``name:k=v,...`` sorted."""
        if not self.raw:
            return self.name
        return self.name + ":" + ",".join(f"{k}={v}" for k, v in self.raw)

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (parameters sorted by name); ``from_record`` reads it."""
        return {
            "name": self.name,
            "label": self.label,
            "params": {k: self.params[k] for k in sorted(self.params)},
            "given": {k: self.given[k] for k in sorted(self.given)},
            "raw": [list(kv) for kv in self.raw],
            "uses_model": self.uses_model,
            "plans_with_model": self.plans_with_model,
        }

    @classmethod
    def from_record(cls, data: Mapping[str, Any]) -> ResolvedMethod:
        """Rebuild a resolved method from ``to_record`` output (the harness's own records)."""
        try:
            return cls(
                name=str(data["name"]),
                params=dict(data["params"]),
                given=dict(data["given"]),
                uses_model=bool(data["uses_model"]),
                plans_with_model=bool(data["plans_with_model"]),
                raw=tuple((str(k), str(v)) for k, v in data["raw"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"not a resolved method record: {exc}") from None


def parse_method_spec(spec: str) -> tuple[str, dict[str, str]]:
    """Split ``name:key=value,key=value`` into the name and raw parameter strings.

    Keys come back with underscores (``max-depth`` is ``max_depth``); a key given twice, a
    part that is not ``key=value`` and a malformed name are ConfigErrors.
    """
    text = spec.strip()
    name, _, rest = text.partition(":")
    name = name.strip()
    if not _NAME.fullmatch(name):
        raise ConfigError(f"bad method {text!r}: a name like fd, symbolic or mcts:ns=5")
    params: dict[str, str] = {}
    for part in filter(None, (x.strip() for x in rest.split(","))):
        key, eq, value = part.partition("=")
        key, value = key.strip(), value.strip()
        if not eq or not _KEY.fullmatch(key) or not value:
            raise ConfigError(f"method parameter {part!r} is not key=value (in {text!r})")
        key = key.replace("-", "_")
        if key in params:
            raise ConfigError(f"parameter {key.replace('_', '-')!r} given twice in {text!r}")
        params[key] = value
    return name, params


def resolve_params(
    name: str,
    known: Mapping[str, Param],
    given_text: Mapping[str, str],
    overrides: Mapping[str, Any],
    *,
    uses_model: Callable[[Mapping[str, Any]], bool],
    plans_with_model: bool,
    unknown: Callable[[list[str]], str] | None = None,
) -> ResolvedMethod:
    """Check and coerce the given parameters of method ``name``; fill in the defaults.

    ``overrides`` (None values ignored) set parameters as the spec's text does. ``unknown``
    words the error for parameters the method lacks (the command line names its flags).
    """
    given: dict[str, Any] = dict(given_text)
    given.update({k: v for k, v in overrides.items() if v is not None})
    bad = sorted(set(given) - set(known))
    if bad:
        if unknown is not None:
            raise ConfigError(unknown(bad))
        names = ", ".join(k.replace("_", "-") for k in bad)
        valid = ", ".join(sorted(k.replace("_", "-") for k in known))
        raise ConfigError(f"method {name}: unknown parameter(s) {names}; valid: {valid}")
    coerced = {key: _coerce(name, key, known[key], v) for key, v in given.items()}
    params = {key: coerced.get(key, p.default) for key, p in known.items()}
    raw = tuple(sorted((k.replace("_", "-"), _text(v)) for k, v in given.items()))
    return ResolvedMethod(
        name=name,
        params=params,
        given=coerced,
        uses_model=uses_model(params),
        plans_with_model=plans_with_model,
        raw=raw,
    )


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return (
        value
        if isinstance(value, str)
        else f"{value:g}"
        if isinstance(value, float)
        else str(value)
    )


def _coerce(method: str, key: str, param: Param, value: Any) -> Any:
    if value is None:
        return None
    try:
        if param.kind is bool and isinstance(value, str):
            if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError(value)
            out: Any = value.lower() in ("true", "1", "yes")
        elif param.kind is int and isinstance(value, float):
            if not value.is_integer():
                raise ValueError(value)
            out = int(value)
        else:
            out = param.kind(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f"method {method}: {key.replace('_', '-')}={value!r} is not a valid "
            f"{param.kind.__name__}"
        ) from None
    if param.choices and out not in param.choices:
        raise ConfigError(
            f"method {method}: {key.replace('_', '-')} must be one of "
            f"{', '.join(param.choices)}, not {value!r}"
        )
    if param.kind in (int, float) and not isinstance(out, bool):
        low, high = param.low, param.high
        if (
            not math.isfinite(out)
            or (low is not None and out < low)
            or (high is not None and out > high)
        ):
            bounds = f"{low:g}..{high:g}" if low is not None and high is not None else "range"
            raise ConfigError(
                f"method {method}: {key.replace('_', '-')}={value!r} is out of range ({bounds})"
            )
    return out
