"""``make_method``: build a whole planning method (a ``Planner``) from ``name:key=value,...``.

An explicit registry maps each method name to its parameters (with types and defaults)
and a builder; no import-by-string. Every method is a ``Planner``, and all but ``cot`` are
``NeuroSymbolicPlanner``s, so the harness records the same stats and trace for each:

- ``fd``: Fast Downward alone on the whole problem (``alias``, default seq-opt-fdss-1).
- ``symbolic``: decomposition (``decomposer`` llm|agenda|landmarks|none, default llm) with
  a symbolic subgoal planner: ``planner=auto`` (default: a capped in-process search, then Fast
  Downward ``alias`` lama-first), ``search`` (in-process only) or ``fd``; Fast Downward
  translates once per problem and runs the search alone per subgoal (``translate=once``)
  or translates every call (``translate=each``, the paper's).
- ``auto``: like ``symbolic`` with ``planner=auto``, and the MCTS planner in the chain for
  sub-problems the probe cannot solve when a model is given (``mcts=true``).
- ``cot``: the chain-of-thought baseline (``nsplan.baselines.cot``).
- ``mcts`` / ``mcts-nodecomp``: the MCTS LLM planner per subgoal / on the whole problem.

Defaults and the paper. ``mcts`` and ``mcts-nodecomp`` default to the paper's configuration
(sec. IV-B, V-A): no symbolic fallback, one round of ``ns`` samples (no re-sampling),
temperature 0.0, no re-split of a failed subgoal, the joined plan kept as it is. nsplan's
improvements are parameters that a label then names: ``fallback=symbolic``,
``resample-rounds=1``, ``temperature=0.7``, ``max-depth=2``, ``eliminate=true``,
``backtracks=3`` (a subgoal proven unreachable from the state the previous sub-plan left
undoes that sub-plan and merges the two, up to 3 times), ``rescue=true`` (a dead end the
backtracking did not undo: the goal planned undivided from the last state that is no dead
end). The one default that differs from the paper for
every model method is ``grammar``/``constrain`` (constrained decoding; the paper's GPT-4o
had none): ``grammar=false``/``constrain=none`` turns it off. ``symbolic`` defaults to
nsplan's own subgoal planner (``planner=auto``: an in-process search, then Fast Downward)
with re-split (``max-depth=2``), redundant-step elimination and the dead-end rescue;
``PAPER_SYMBOLIC`` is the paper's reading (Fast Downward per subgoal, nothing else), the
spec ``--preset paper`` uses. docs/bench.md lists every difference.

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

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError
from nsplan.pipeline.builders import (
    build_auto,
    build_cot,
    build_fd,
    build_mcts,
    build_mcts_nodecomp,
    build_symbolic,
    decomposer_uses_model,
)
from nsplan.pipeline.planner import DECOMPOSITION_SHARE
from nsplan.pipeline.spec import Param, ResolvedMethod, parse_method_spec, resolve_params
from nsplan.planners import FD_CONFIGS

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.planners import Planner

__all__ = [
    "METHODS",
    "PAPER_SYMBOLIC",
    "ResolvedMethod",
    "make_method",
    "parse_method_spec",
    "resolve_method",
]


#: Fast Downward configurations a method's ``alias`` may name (checked before any run: an
#: unknown one would otherwise fail every run of the method, one record at a time).
_ALIASES = tuple(sorted(FD_CONFIGS))
_DECOMP = Param(str, "llm", ("llm", "agenda", "landmarks", "none"))
#: Levels of landmark steps below each goal literal (``decomposer=landmarks``): 1 is what
#: must hold just before the literal (the shaker shaken with the cocktail); 3 adds the
#: landmarks' landmarks (the shot holding an ingredient). 1 is faster with shorter plans
#: on the paper domains (benchmarks/bench_landmarks.py).
_LANDMARK_DEPTH = Param(int, 1, low=1, high=10)


def _common(*, max_depth: int, eliminate: bool, rescue: bool, backtracks: int) -> dict[str, Param]:
    return {
        "max_depth": Param(int, max_depth, low=0, high=20),
        "subgoal_time": Param(float, None, low=1e-3, high=1e9),
        "merge": Param(int, 0, low=0, high=1_000_000),
        "grammar": Param(bool, True),
        "val": Param(str, None),
        "eliminate": Param(bool, eliminate),
        "rescue": Param(bool, rescue),
        "backtracks": Param(int, backtracks, low=0, high=100),
    }


#: nsplan's own pipeline defaults (symbolic, auto): re-split a failed subgoal, drop
#: redundant steps of the joined plan.
_COMMON = _common(max_depth=2, eliminate=True, rescue=True, backtracks=3)
#: The paper's MCTS LLM planner: no re-split, the joined plan as the sub-plans made it.
_COMMON_PAPER = _common(max_depth=0, eliminate=False, rescue=False, backtracks=0)
#: ``nsplan.mcts.CONSTRAIN_MODES``, named here without importing the planner.
CONSTRAIN_CHOICES = ("grammar", "grammar-first", "applicable", "applicable-to-goal", "none")
_MCTS: dict[str, Param] = {
    "ns": Param(int, 5, low=1, high=1000),
    "iterations": Param(int, 1000, low=1, high=100_000_000),
    "temperature": Param(float, 0.0, low=0.0, high=10.0),
    "constrain": Param(str, "grammar", CONSTRAIN_CHOICES),
    "resample_rounds": Param(int, 0, low=0, high=100),
    "fallback": Param(str, "none", ("symbolic", "none")),
    "tree_dir": Param(str, None),
}

#: The share of the time limit the LLM decomposition may use before the undivided goal is
#: planned instead (nsplan's budget; 1 = no share: the decomposition may use it all and a
#: decomposition that runs out of time fails the run, as in the paper).
_SHARE = Param(float, DECOMPOSITION_SHARE, low=0.01, high=1.0)

#: How Fast Downward plans sub-problems: ``once`` translates once per problem and runs the
#: search alone per subgoal (``nsplan.planners.fd_reuse``); ``each`` translates every call.
_TRANSLATE = Param(str, "once", ("once", "each"))

#: Seconds of plan-neighbourhood re-optimisation after the joined plan validates
#: (``nsplan.pipeline.improve``; 0 = off), at most a tenth of the time limit and what is
#: left of it. A quarter second finds most of what 2 s finds on the paper domains (the
#: 2-step windows Gripper-new and Barman-new gain from are re-planned in the first 0.1 s;
#: benchmarks/bench_improve.py). Named ``reoptimize-time`` so that it is not read as
#: ``improve``, the auto probe's A* state cap.
_REOPTIMIZE = Param(float, 0.25, low=0.0, high=1e6)

#: The paper's Symbolic LLM planner: the model decomposes, Fast Downward (lama-first, a
#: complete satisficing configuration: the paper names none for its subgoal planner, and
#: seq-opt-fdss-1's time slices need 12 s per call) solves every subgoal, nothing else
#: (``reoptimize-time=0``: the joined plan is not improved); ``translate=each``: Fast
#: Downward translates every sub-problem, as the paper's did.
PAPER_SYMBOLIC = (
    "symbolic:backtracks=0,decomposition-share=1,eliminate=false,max-depth=0,planner=fd,"
    "reoptimize-time=0,rescue=false,translate=each"
)


@dataclass(frozen=True, slots=True)
class _Method:
    params: Mapping[str, Param]
    build: Callable[[dict[str, Any], LanguageModel | None, int, UsageLedger | None], Planner]
    #: Whether the method asks a language model, given its resolved parameters.
    uses_model: Callable[[Mapping[str, Any]], bool]
    #: Whether the method's actions are meant to come from the model (CoT, MCTS): its
    #: success is then split into pure (the model's actions alone) and assisted.
    plans_with_model: bool = False


METHODS: dict[str, _Method] = {
    "fd": _Method(
        {"alias": Param(str, "seq-opt-fdss-1", _ALIASES), "val": Param(str, None)},
        build_fd,
        uses_model=lambda p: False,
    ),
    "symbolic": _Method(
        {
            "decomposer": _DECOMP,
            "landmark_depth": _LANDMARK_DEPTH,
            "planner": Param(str, "auto", ("auto", "search", "fd")),
            "improve": Param(int, 0, low=0, high=1_000_000),
            "alias": Param(str, "lama-first", _ALIASES),
            "translate": _TRANSLATE,
            "decomposition_share": _SHARE,
            "reoptimize_time": _REOPTIMIZE,
            **_COMMON,
        },
        build_symbolic,
        uses_model=decomposer_uses_model,
    ),
    "auto": _Method(
        {
            "decomposer": _DECOMP,
            "landmark_depth": _LANDMARK_DEPTH,
            "alias": Param(str, "lama-first", _ALIASES),
            "translate": _TRANSLATE,
            "mcts": Param(bool, True),
            "decomposition_share": _SHARE,
            "reoptimize_time": _REOPTIMIZE,
            **_COMMON,
            **_MCTS,
        },
        build_auto,
        uses_model=lambda p: bool(p["decomposer"] == "llm" or p["mcts"]),
    ),
    "cot": _Method(
        {"grammar": Param(bool, True)},
        build_cot,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
    "mcts": _Method(
        {"decomposer": _DECOMP, **_COMMON_PAPER, **_MCTS},
        build_mcts,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
    "mcts-nodecomp": _Method(
        {**_COMMON_PAPER, **_MCTS},
        build_mcts_nodecomp,
        uses_model=lambda p: True,
        plans_with_model=True,
    ),
}


def resolve_method(
    spec: str,
    *,
    flags: Mapping[str, Any] | None = None,
    **overrides: Any,
) -> ResolvedMethod:
    """Resolve ``spec`` (``"mcts:ns=3"``) against the registry: names, types and ranges.

    ``overrides`` set parameters too (None values are ignored, so CLI flags that were not
    given change nothing). ``flags`` are overrides from command-line flags: one the method
    does not take is refused as ``--flag does not apply to --method NAME``. Unknown names,
    parameters or bad values raise ``ConfigError`` before anything runs.
    """
    name, raw = parse_method_spec(spec)
    method = METHODS.get(name)
    if method is None:
        raise ConfigError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    flag_values = {k: v for k, v in (flags or {}).items() if v is not None}
    for key in sorted(flag_values):
        if key not in method.params:
            raise ConfigError(f"--{key.replace('_', '-')} does not apply to --method {name}")
    return resolve_params(
        name,
        method.params,
        raw,
        {**overrides, **flag_values},
        uses_model=method.uses_model,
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
    an already resolved method. ``ledger`` books every model call of the method; without
    one the method gets its own, shared by all its stages, so usage is never counted apart.
    """
    from nsplan.llm import UsageLedger

    resolved = spec if isinstance(spec, ResolvedMethod) else resolve_method(spec, **overrides)
    if isinstance(spec, ResolvedMethod) and overrides:
        raise ConfigError("overrides apply to a spec string, not to a resolved method")
    book = ledger if ledger is not None else UsageLedger()
    return METHODS[resolved.name].build(dict(resolved.params), model, seed, book)
