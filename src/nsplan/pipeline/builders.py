"""The builders of the registered methods: each turns resolved parameters into a ``Planner``.

``nsplan.pipeline.methods`` maps each method name to its parameters and one of these; a
builder gets every parameter resolved (defaults filled in), the model (None for a method
that asks none), the seed and the usage ledger every model call of the method books to.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nsplan.baselines.cot import CoTPlanner
from nsplan.decomposition.agenda import AgendaDecomposer
from nsplan.decomposition.base import Decomposer, NoDecomposer
from nsplan.decomposition.landmarks import LandmarkDecomposer
from nsplan.errors import ConfigError
from nsplan.mcts import MCTSPlanner, adapter_prompt, planning_examples
from nsplan.mcts.planner import MODEL_SHARE
from nsplan.pipeline.auto import AutoPlanner
from nsplan.pipeline.improve import PlanImprover
from nsplan.pipeline.planner import DECOMPOSITION_SHARE, NeuroSymbolicPlanner
from nsplan.planners import Budget, FastDownwardReuse, PlanResult, make_planner
from nsplan.planners.search import WeightedAStar

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.model import Task
    from nsplan.planners import Planner

__all__ = [
    "build_auto",
    "build_cot",
    "build_fd",
    "build_mcts",
    "build_mcts_nodecomp",
    "build_symbolic",
    "decomposer_uses_model",
]


def _need_model(model: LanguageModel | None, what: str) -> LanguageModel:
    if model is None:
        raise ConfigError(f"{what} needs a language model (give --llm SPEC)")
    return model


def _decomposer(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Decomposer:
    if p["decomposer"] == "agenda":
        return AgendaDecomposer(merge_steps=p["merge"])
    if p["decomposer"] == "landmarks":
        agenda = AgendaDecomposer(merge_steps=p["merge"])
        return LandmarkDecomposer(agenda=agenda, depth=p.get("landmark_depth", 1))
    if p["decomposer"] == "none":
        return NoDecomposer()
    from nsplan.decomposition.llm import LLMDecomposer

    return LLMDecomposer(
        _need_model(model, "decomposer=llm"), constrain=p["grammar"], seed=seed, ledger=ledger
    )


def _subgoal_fd(p: dict[str, Any]) -> Planner:
    """Fast Downward for sub-problems: one translation per problem unless ``translate=each``."""
    if p["translate"] == "once":
        return FastDownwardReuse(alias=p["alias"])
    return make_planner("fd", alias=p["alias"])


def _symbolic_planner(p: dict[str, Any]) -> Planner:
    if p["planner"] == "search":
        return WeightedAStar(weight=float("inf"))
    fd = _subgoal_fd(p)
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
    reoptimize = p.get("reoptimize_time", 0.0)
    return NeuroSymbolicPlanner(
        decomposer,
        sub,
        decomposition_share=None if share is None or share >= 1.0 else share,
        max_depth=p["max_depth"],
        subgoal_time_s=p["subgoal_time"],
        eliminate=p["eliminate"],
        rescue=p.get("rescue", False),
        backtracks=p.get("backtracks", 0),
        val=p["val"],
        ledger=ledger,
        name=name,
        improver=PlanImprover(reoptimize) if reoptimize > 0 else None,
    )


def build_fd(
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


def build_symbolic(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return _wrap(p, _decomposer(p, model, seed, ledger), _symbolic_planner(p), ledger, "symbolic")


def build_auto(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    fd = _subgoal_fd(p)
    chain: list[Planner] = []
    if p["mcts"] and model is not None:
        q = dict(p, fallback="none")  # the MCTS parameters are the method's own
        # Fast Downward follows in the chain: the model keeps it a reserve.
        chain.append(_PerDomainMCTS(q, model, seed, ledger, None, model_share=_model_share()))
    chain.append(fd)
    return _wrap(p, _decomposer(p, model, seed, ledger), AutoPlanner(chain), ledger, "auto")


def build_cot(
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
    auto = {"planner": "auto", "alias": "lama-first", "translate": "once"}
    fallback = _symbolic_planner(auto) if symbolic else None
    share = _model_share() if symbolic else 1.0
    sub = _PerDomainMCTS(p, model, seed, ledger, fallback, model_share=share)
    return _wrap(p, _decomposer(p, model, seed, ledger), sub, ledger, name, has_fallback=symbolic)


def _model_share() -> float:
    """Return the MCTS planner's model share when a symbolic planner follows it."""
    return MODEL_SHARE


def build_mcts(
    p: dict[str, Any], model: LanguageModel | None, seed: int, ledger: UsageLedger | None
) -> Planner:
    return _mcts_method(p, model, seed, ledger, "mcts")


def build_mcts_nodecomp(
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


def decomposer_uses_model(p: Mapping[str, Any]) -> bool:
    return bool(p["decomposer"] == "llm")
