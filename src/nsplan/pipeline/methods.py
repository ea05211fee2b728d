"""``make_method``: build a whole planning method (a ``Planner``) from ``name:key=value,...``.

An explicit registry maps each method name to its parameters (with types and defaults)
and a builder; no import-by-string. Every method is a ``Planner``, and all but ``cot`` are
``NeuroSymbolicPlanner``s, so the harness records the same stats and trace for each:

- ``fd``: Fast Downward alone on the whole problem (``alias``, default seq-opt-fdss-1).
- ``symbolic``: decomposition (``decomposer`` llm|agenda|none, default llm) with a symbolic
  subgoal planner: ``planner=auto`` (default: a capped in-process search, then Fast
  Downward ``alias`` lama-first), ``search`` (in-process only) or ``fd``.
- ``auto``: like ``symbolic`` with ``planner=auto``, and the MCTS planner in the chain for
  sub-problems the probe cannot solve when a model is given (``mcts=true``).
- ``cot``: the chain-of-thought baseline (``nsplan.baselines.cot``).
- ``mcts`` / ``mcts-nodecomp``: the MCTS LLM planner per subgoal / on the whole problem.

Defaults and the paper. ``mcts`` and ``mcts-nodecomp`` default to the paper's configuration
(sec. IV-B, V-A): no symbolic fallback, one round of ``ns`` samples (no re-sampling),
temperature 0.0, no re-split of a failed subgoal, the joined plan kept as it is. nsplan's
improvements are parameters that a label then names: ``fallback=symbolic``,
``resample-rounds=1``, ``temperature=0.7``, ``max-depth=2``, ``eliminate=true``. The one
default that differs from the paper for every model method is ``grammar``/``constrain``
(constrained decoding; the paper's GPT-4o had none): ``grammar=false``/``constrain=none``
turns it off. ``symbolic`` defaults to nsplan's own subgoal planner (``planner=auto``: an
in-process search, then Fast Downward) with re-split (``max-depth=2``) and redundant-step
elimination; ``PAPER_SYMBOLIC`` is the paper's reading (Fast Downward per subgoal, nothing
else), the spec ``--preset paper`` uses. docs/bench.md lists every difference.

Budget shares. A method with a symbolic fallback (``symbolic`` and ``auto``, whose subgoal
planner can take the undivided goal; ``mcts`` with ``fallback=symbolic``) gives its model
stages a bounded share of the time limit: the decomposition at most ``DECOMPOSITION_SHARE``
of it (then the undivided goal; ``decomposition-share=1`` lifts it, as ``PAPER_SYMBOLIC``
does), each MCTS sub-problem's sampling at most
``nsplan.mcts.planner.MODEL_SHARE`` of that sub-problem's time (then the symbolic planner). So a
model that is slow under load cannot spend the time the symbolic planner needed. Without a
fallback (the paper's ``mcts``) the model may use the whole budget, and a decomposition that
runs out of it fails the run, as it would have in the paper.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nsplan.baselines.cot import CoTPlanner
from nsplan.decomposition.agenda import AgendaDecomposer
from nsplan.decomposition.base import Decomposer, NoDecomposer
from nsplan.errors import ConfigError
from nsplan.mcts import MCTSPlanner, adapter_prompt, planning_examples
from nsplan.mcts.planner import MODEL_SHARE
from nsplan.pipeline.auto import AutoPlanner
from nsplan.pipeline.planner import DECOMPOSITION_SHARE, NeuroSymbolicPlanner
from nsplan.planners import Budget, PlanResult, make_planner
from nsplan.planners.bitset import WeightedAStar

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.model import Task
    from nsplan.planners import Planner

__all__ = [
    "METHODS",
    "PAPER_SYMBOLIC",
    "ResolvedMethod",
    "make_method",
    "parse_method_spec",
    "resolve_method",
]


@dataclass(frozen=True, slots=True)
class _Param:
    kind: type
    default: Any
    choices: tuple[str, ...] = ()
    #: Inclusive bounds of a number (None: unbounded); NaN and infinities are refused.
    low: float | None = None
    high: float | None = None


_DECOMP = _Param(str, "llm", ("llm", "agenda", "none"))


def _common(*, max_depth: int, eliminate: bool) -> dict[str, _Param]:
    return {
        "max_depth": _Param(int, max_depth, low=0, high=20),
        "subgoal_time": _Param(float, None, low=1e-3, high=1e9),
        "merge": _Param(int, 0, low=0, high=1_000_000),
        "grammar": _Param(bool, True),
        "val": _Param(str, None),
        "eliminate": _Param(bool, eliminate),
    }


#: nsplan's own pipeline defaults (symbolic, auto): re-split a failed subgoal, drop
#: redundant steps of the joined plan.
_COMMON = _common(max_depth=2, eliminate=True)
#: The paper's MCTS LLM planner: no re-split, the joined plan as the sub-plans made it.
_COMMON_PAPER = _common(max_depth=0, eliminate=False)
_MCTS: dict[str, _Param] = {
    "ns": _Param(int, 5, low=1, high=1000),
    "iterations": _Param(int, 1000, low=1, high=100_000_000),
    "temperature": _Param(float, 0.0, low=0.0, high=10.0),
    "constrain": _Param(str, "grammar", ("grammar", "grammar-first", "none")),
    "resample_rounds": _Param(int, 0, low=0, high=100),
    "fallback": _Param(str, "none", ("symbolic", "none")),
    "tree_dir": _Param(str, None),
}

#: The share of the time limit the LLM decomposition may use before the undivided goal is
#: planned instead (nsplan's budget; 1 = no share: the decomposition may use it all and a
#: decomposition that runs out of time fails the run, as in the paper).
_SHARE = _Param(float, DECOMPOSITION_SHARE, low=0.01, high=1.0)

#: The paper's Symbolic LLM planner: the model decomposes, Fast Downward (lama-first, a
#: complete satisficing configuration: the paper names none for its subgoal planner, and
#: seq-opt-fdss-1's time slices need 12 s per call) solves every subgoal, nothing else.
PAPER_SYMBOLIC = "symbolic:decomposition-share=1,eliminate=false,max-depth=0,planner=fd"


@dataclass(frozen=True, slots=True)
class _Method:
    params: Mapping[str, _Param]
    build: Callable[[dict[str, Any], LanguageModel | None, int, UsageLedger | None], Planner]
    #: Whether the method asks a language model, given its resolved parameters.
    uses_model: Callable[[Mapping[str, Any]], bool]
    #: Whether the method's actions are meant to come from the model (CoT, MCTS): its
    #: success is then split into pure (the model's actions alone) and assisted.
    plans_with_model: bool = False


@dataclass(frozen=True, slots=True)
class ResolvedMethod:
    """A method spec resolved once against the registry: every parameter with its value.

    ``params`` holds every parameter of the method (given or default), so a record says
    exactly what ran; ``given`` holds only those the spec or the overrides named.
    """

    name: str
    params: Mapping[str, Any]
    given: Mapping[str, Any]
    uses_model: bool
    plans_with_model: bool

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (parameters sorted by name)."""
        return {
            "name": self.name,
            "params": {k: self.params[k] for k in sorted(self.params)},
            "given": {k: self.given[k] for k in sorted(self.given)},
            "uses_model": self.uses_model,
            "plans_with_model": self.plans_with_model,
        }


def _need_model(model: LanguageModel | None, what: str) -> LanguageModel:
    if model is None:
        raise ConfigError(f"{what} needs a language model (give --llm SPEC)")
    return model


def _decomposer(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Decomposer:
    if p["decomposer"] == "agenda":
        return AgendaDecomposer(merge_steps=p["merge"])
    if p["decomposer"] == "none":
        return NoDecomposer()
    from nsplan.decomposition.llm import LLMDecomposer

    return LLMDecomposer(
        _need_model(model, "decomposer=llm"), constrain=p["grammar"], seed=seed, ledger=ledger
    )


def _symbolic_planner(p: dict[str, Any]) -> Planner:
    if p["planner"] == "search":
        return WeightedAStar(weight=float("inf"))
    fd = make_planner("fd", alias=p["alias"])
    if p["planner"] == "fd":
        return fd
    return AutoPlanner([fd], improve_states=p.get("improve", 0))


def _wrap(
    p: dict[str, Any],
    decomposer: Decomposer,
    sub: Planner,
    ledger: UsageLedger | None,
    name: str,
    *,
    has_fallback: bool = True,
) -> NeuroSymbolicPlanner:
    """Build the pipeline; ``has_fallback``: a symbolic planner can take the undivided goal."""
    share = p.get("decomposition_share", DECOMPOSITION_SHARE) if has_fallback else None
    return NeuroSymbolicPlanner(
        decomposer,
        sub,
        decomposition_share=None if share is None or share >= 1.0 else share,
        max_depth=p["max_depth"],
        subgoal_time_s=p["subgoal_time"],
        eliminate=p["eliminate"],
        val=p["val"],
        ledger=ledger,
        name=name,
    )


def _build_fd(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return NeuroSymbolicPlanner(
        NoDecomposer(),
        make_planner("fd", alias=p["alias"]),
        max_depth=0,
        eliminate=False,
        pre_ground=False,
        val=p["val"],
        ledger=ledger,
        name="fd",
    )


def _build_symbolic(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return _wrap(p, _decomposer(p, model, seed, ledger), _symbolic_planner(p), ledger, "symbolic")


def _build_auto(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    fd = make_planner("fd", alias=p["alias"])
    chain: list[Planner] = []
    if p["mcts"] and model is not None:
        q = {k: v for k, v in p.items()} | {"fallback": "none"}
        for name, spec in _MCTS.items():
            q.setdefault(name, spec.default)
        # Fast Downward follows in the chain: the model keeps it a reserve.
        chain.append(_PerDomainMCTS(q, model, seed, ledger, None, model_share=_model_share()))
    chain.append(fd)
    return _wrap(p, _decomposer(p, model, seed, ledger), AutoPlanner(chain), ledger, "auto")


def _build_cot(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    model = _need_model(model, "method cot")
    planner: Planner = CoTPlanner(model, constrain=p["grammar"], seed=seed, ledger=ledger)
    return planner


def _mcts_method(
    p: dict[str, Any],
    model: LanguageModel | None,
    seed: int,
    ledger: UsageLedger | None,
    name: str,
) -> Planner:
    model = _need_model(model, f"method {name}")
    symbolic = p["fallback"] == "symbolic"
    fallback = _symbolic_planner({"planner": "auto", "alias": "lama-first"}) if symbolic else None
    share = _model_share() if symbolic else 1.0
    sub = _PerDomainMCTS(p, model, seed, ledger, fallback, model_share=share)
    return _wrap(p, _decomposer(p, model, seed, ledger), sub, ledger, name, has_fallback=symbolic)


def _model_share() -> float:
    """Return the MCTS planner's model share when a symbolic planner follows it."""
    return MODEL_SHARE


def _build_mcts(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return _mcts_method(p, model, seed, ledger, "mcts")


def _build_mcts_nodecomp(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return _mcts_method(
        dict(p, decomposer="none", max_depth=0), model, seed, ledger, "mcts-nodecomp"
    )


class _PerDomainMCTS:
    """Build the MCTS planner on first use per domain: its examples depend on the domain."""

    def __init__(
        self,
        p: dict[str, Any],
        model: LanguageModel,
        seed: int,
        ledger: UsageLedger | None,
        fallback: Planner | None,
        *,
        model_share: float = 1.0,
    ) -> None:
        self._p, self._model, self._seed, self._ledger = p, model, seed, ledger
        self._fallback = fallback
        self._model_share = model_share
        self._by_domain: dict[str, Planner] = {}

    @property
    def name(self) -> str:
        """Return the record name."""
        return "mcts"

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Solve with the MCTS planner built for this task's domain."""
        planner = self._by_domain.get(task.domain_pddl)
        if planner is None:
            p = self._p
            # A tuned policy is prompted without examples (its adapter names its prompt).
            tuned = adapter_prompt(self._model) is not None
            kwargs: dict[str, Any] = {
                "examples": () if tuned else planning_examples(task, 3, self._seed),
                "ns": p["ns"],
                "iterations": p["iterations"],
                "constrain": p["constrain"],
                "resample_rounds": p["resample_rounds"],
                "fallback": self._fallback,
                "seed": self._seed,
                "tree_dir": Path(p["tree_dir"]) if p["tree_dir"] else None,
                "ledger": self._ledger,
                "temperature": p["temperature"],
                "model_share": self._model_share,
            }
            planner = MCTSPlanner(self._model, **kwargs)
            self._by_domain[task.domain_pddl] = planner
        result: PlanResult = planner.solve(task, budget)
        return result


def _decomposer_uses_model(p: Mapping[str, Any]) -> bool:
    return bool(p["decomposer"] == "llm")


METHODS: dict[str, _Method] = {
    "fd": _Method(
        {"alias": _Param(str, "seq-opt-fdss-1"), "val": _Param(str, None)},
        _build_fd,
        uses_model=lambda p: False,
    ),
    "symbolic": _Method(
        {
            "decomposer": _DECOMP,
            "planner": _Param(str, "auto", ("auto", "search", "fd")),
            "improve": _Param(int, 0, low=0, high=1_000_000),
            "alias": _Param(str, "lama-first"),
            "decomposition_share": _SHARE,
            **_COMMON,
        },
        _build_symbolic,
        uses_model=_decomposer_uses_model,
    ),
    "auto": _Method(
        {
            "decomposer": _DECOMP,
            "alias": _Param(str, "lama-first"),
            "mcts": _Param(bool, True),
            "decomposition_share": _SHARE,
            **_COMMON,
            **_MCTS,
        },
        _build_auto,
        uses_model=lambda p: bool(p["decomposer"] == "llm" or p["mcts"]),
    ),
    "cot": _Method(
        {"grammar": _Param(bool, True)},
        _build_cot,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
    "mcts": _Method(
        {"decomposer": _DECOMP, **_COMMON_PAPER, **_MCTS},
        _build_mcts,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
    "mcts-nodecomp": _Method(
        {**_COMMON_PAPER, **_MCTS},
        _build_mcts_nodecomp,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
}


def parse_method_spec(spec: str) -> tuple[str, dict[str, str]]:
    """Split ``name:key=value,key=value`` into the name and raw parameter strings."""
    name, _, rest = spec.strip().partition(":")
    params: dict[str, str] = {}
    for part in filter(None, (x.strip() for x in rest.split(","))):
        key, eq, value = part.partition("=")
        if not eq or not key.strip():
            raise ConfigError(f"method parameter {part!r} is not key=value (in {spec!r})")
        params[key.strip().replace("-", "_")] = value.strip()
    return name, params


def _coerce(method: str, key: str, param: _Param, value: Any) -> Any:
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


def resolve_method(spec: str, **overrides: Any) -> ResolvedMethod:
    """Resolve ``spec`` (``"mcts:ns=3"``) against the registry: names, types and ranges.

    ``overrides`` set parameters too (None values are ignored, so CLI flags that were not
    given change nothing). Unknown names, parameters or bad values raise ``ConfigError``
    before anything runs.
    """
    name, raw = parse_method_spec(spec)
    method = METHODS.get(name)
    if method is None:
        raise ConfigError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    given: dict[str, Any] = dict(raw)
    given.update({k: v for k, v in overrides.items() if v is not None})
    unknown = sorted(set(given) - set(method.params))
    if unknown:
        names = ", ".join(k.replace("_", "-") for k in unknown)
        valid = ", ".join(sorted(k.replace("_", "-") for k in method.params))
        raise ConfigError(f"method {name}: unknown parameter(s) {names}; valid: {valid}")
    coerced = {key: _coerce(name, key, method.params[key], v) for key, v in given.items()}
    params = {key: coerced.get(key, p.default) for key, p in method.params.items()}
    return ResolvedMethod(
        name=name,
        params=params,
        given=coerced,
        uses_model=method.uses_model(params),
        plans_with_model=method.plans_with_model,
    )


def make_method(
    spec: str | ResolvedMethod,
    *,
    model: LanguageModel | None = None,
    seed: int = 0,
    ledger: UsageLedger | None = None,
    **overrides: Any,
) -> Planner:
    """Build the method ``spec`` names (``"symbolic:decomposer=agenda"``) as a ``Planner``.

    ``spec`` may be a string (resolved here with ``overrides``, see ``resolve_method``) or
    an already resolved method. ``ledger`` books every model call of the method.
    """
    resolved = spec if isinstance(spec, ResolvedMethod) else resolve_method(spec, **overrides)
    if isinstance(spec, ResolvedMethod) and overrides:
        raise ConfigError("overrides apply to a spec string, not to a resolved method")
    return METHODS[resolved.name].build(dict(resolved.params), model, seed, ledger)
