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
- ``cot``: the chain-of-thought baseline (``nsplan.pipeline.cot``).
- ``mcts`` / ``mcts-nodecomp``: the MCTS LLM planner per subgoal / on the whole problem.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError
from nsplan.pipeline.agenda import AgendaDecomposer
from nsplan.pipeline.auto import AutoPlanner
from nsplan.pipeline.decomposition import Decomposer, NoDecomposer
from nsplan.pipeline.planner import NeuroSymbolicPlanner
from nsplan.pipeline.search import WeightedAStar
from nsplan.planners import Budget, PlanResult, make_planner

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.model import Task
    from nsplan.planners import Planner

__all__ = ["METHODS", "make_method", "parse_method_spec"]


@dataclass(frozen=True, slots=True)
class _Param:
    kind: type
    default: Any
    choices: tuple[str, ...] = ()


_DECOMP = _Param(str, "llm", ("llm", "agenda", "none"))
_COMMON: dict[str, _Param] = {
    "max_depth": _Param(int, 2),
    "subgoal_time": _Param(float, None),
    "merge": _Param(int, 0),
    "grammar": _Param(bool, True),
    "val": _Param(str, None),
    "eliminate": _Param(bool, True),
}
_MCTS: dict[str, _Param] = {
    "ns": _Param(int, 5),
    "iterations": _Param(int, 1000),
    "temperature": _Param(float, None),
    "constrain": _Param(str, "grammar", ("grammar", "none")),
    "resample_rounds": _Param(int, 1),
    "fallback": _Param(str, "symbolic", ("symbolic", "none")),
    "tree_dir": _Param(str, None),
}


@dataclass(frozen=True, slots=True)
class _Method:
    params: Mapping[str, _Param]
    build: Callable[[dict[str, Any], LanguageModel | None, int, UsageLedger | None], Planner]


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
    from nsplan.pipeline.decompose_llm import LLMDecomposer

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
    p: dict[str, Any], decomposer: Decomposer, sub: Planner, ledger: UsageLedger | None, name: str
) -> NeuroSymbolicPlanner:
    return NeuroSymbolicPlanner(
        decomposer,
        sub,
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
        chain.append(_PerDomainMCTS(q, model, seed, ledger, None))
    chain.append(fd)
    return _wrap(p, _decomposer(p, model, seed, ledger), AutoPlanner(chain), ledger, "auto")


def _build_cot(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    model = _need_model(model, "method cot")
    cot = _optional("nsplan.pipeline.cot", "the CoT planner")
    planner: Planner = cot.CoTPlanner(model, constrain=p["grammar"], seed=seed, ledger=ledger)
    return planner


def _mcts_method(
    p: dict[str, Any],
    model: LanguageModel | None,
    seed: int,
    ledger: UsageLedger | None,
    name: str,
) -> Planner:
    model = _need_model(model, f"method {name}")
    fallback = _symbolic_planner({"planner": "auto", "alias": "lama-first"})
    sub = _PerDomainMCTS(p, model, seed, ledger, fallback if p["fallback"] == "symbolic" else None)
    return _wrap(p, _decomposer(p, model, seed, ledger), sub, ledger, name)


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


def _optional(module: str, what: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ConfigError(f"{what} needs {module}, which is not installed here: {exc}") from None


class _PerDomainMCTS:
    """Build the MCTS planner on first use per domain: its examples depend on the domain."""

    def __init__(
        self,
        p: dict[str, Any],
        model: LanguageModel,
        seed: int,
        ledger: UsageLedger | None,
        fallback: Planner | None,
    ) -> None:
        self._mod = _optional("nsplan.mcts", "the MCTS planner")
        self._p, self._model, self._seed, self._ledger = p, model, seed, ledger
        self._fallback = fallback
        self._by_domain: dict[str, Planner] = {}

    @property
    def name(self) -> str:
        """Return the record name."""
        return "mcts"

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Solve with the MCTS planner built for this task's domain."""
        planner = self._by_domain.get(task.domain_pddl)
        if planner is None:
            from pathlib import Path

            from nsplan.pipeline.examples import planning_examples

            p = self._p
            # A tuned policy is prompted without examples (its adapter names its prompt).
            tuned = self._mod.adapter_prompt(self._model) is not None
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
            }
            if p["temperature"] is not None:
                kwargs["temperature"] = p["temperature"]
            planner = self._mod.MCTSPlanner(self._model, **kwargs)
            self._by_domain[task.domain_pddl] = planner
        result: PlanResult = planner.solve(task, budget)
        return result


METHODS: dict[str, _Method] = {
    "fd": _Method({"alias": _Param(str, "seq-opt-fdss-1"), "val": _Param(str, None)}, _build_fd),
    "symbolic": _Method(
        {
            "decomposer": _DECOMP,
            "planner": _Param(str, "auto", ("auto", "search", "fd")),
            "improve": _Param(int, 0),
            "alias": _Param(str, "lama-first"),
            **_COMMON,
        },
        _build_symbolic,
    ),
    "auto": _Method(
        {
            "decomposer": _DECOMP,
            "alias": _Param(str, "lama-first"),
            "mcts": _Param(bool, True),
            **_COMMON,
            **_MCTS,
        },
        _build_auto,
    ),
    "cot": _Method({"grammar": _Param(bool, True)}, _build_cot),
    "mcts": _Method({"decomposer": _DECOMP, **_COMMON, **_MCTS}, _build_mcts),
    "mcts-nodecomp": _Method({**_COMMON, **_MCTS}, _build_mcts_nodecomp),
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
        else:
            out = param.kind(value)
    except (TypeError, ValueError):
        raise ConfigError(
            f"method {method}: {key}={value!r} is not a valid {param.kind.__name__}"
        ) from None
    if param.choices and out not in param.choices:
        raise ConfigError(f"method {method}: {key} must be one of {', '.join(param.choices)}")
    return out


def make_method(
    spec: str,
    *,
    model: LanguageModel | None = None,
    seed: int = 0,
    ledger: UsageLedger | None = None,
    **overrides: Any,
) -> Planner:
    """Build the method ``spec`` names (``"symbolic:decomposer=agenda"``) as a ``Planner``.

    ``overrides`` set parameters too (None values are ignored, so CLI flags that were not
    given change nothing). Unknown names or parameters raise ``ConfigError`` listing the
    valid ones.
    """
    name, raw = parse_method_spec(spec)
    method = METHODS.get(name)
    if method is None:
        raise ConfigError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    given: dict[str, Any] = dict(raw)
    given.update({k: v for k, v in overrides.items() if v is not None})
    unknown = sorted(set(given) - set(method.params))
    if unknown:
        raise ConfigError(
            f"method {name}: unknown parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(method.params))}"
        )
    params = {
        key: _coerce(name, key, p, given[key]) if key in given else p.default
        for key, p in method.params.items()
    }
    return method.build(params, model, seed, ledger)
