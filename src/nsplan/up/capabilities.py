"""What the nsplan engines accept: the unified-planning problem kind, and their credits.

nsplan reads a unified-planning problem as the PDDL text ``unified_planning.io.PDDLWriter``
writes, so the kind declared here is what nsplan's PDDL reader takes (``nsplan.pddl``):
classical action-based problems with flat or hierarchical types; negative, disjunctive,
equality, existential and universal conditions; conditional and ``forall`` effects; boolean
assignments of fluent values (the writer rewrites them as conditional effects); and
integer action costs, constant or read from static fluents, with the action-cost or
plan-length metric. Everything else (numeric or object fluents, time, processes, trajectory
constraints, hierarchical tasks, oversubscription) is refused before any conversion, so a
user learns it from one message instead of a PDDL error about text they never wrote.
Derived predicates, which nsplan reads, have no unified-planning form and so no feature here.
"""

from __future__ import annotations

from typing import Any

from unified_planning.engines import Credits
from unified_planning.model import ProblemKind
from unified_planning.model.problem_kind_versioning import LATEST_PROBLEM_KIND_VERSION

__all__ = ["CREDITS", "NsplanKinds", "supported_kind", "unsupported_features"]

#: Each feature group of ``ProblemKind`` with the features of it nsplan supports.
_FEATURES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("problem_class", ("ACTION_BASED",)),
    ("typing", ("FLAT_TYPING", "HIERARCHICAL_TYPING")),
    (
        "conditions_kind",
        (
            "NEGATIVE_CONDITIONS",
            "DISJUNCTIVE_CONDITIONS",
            "EQUALITIES",
            "EXISTENTIAL_CONDITIONS",
            "UNIVERSAL_CONDITIONS",
        ),
    ),
    (
        "effects_kind",
        (
            "CONDITIONAL_EFFECTS",
            "FORALL_EFFECTS",
            "STATIC_FLUENTS_IN_BOOLEAN_ASSIGNMENTS",
            "FLUENTS_IN_BOOLEAN_ASSIGNMENTS",
        ),
    ),
    ("quality_metrics", ("ACTIONS_COST", "PLAN_LENGTH")),
    ("actions_cost_kind", ("INT_NUMBERS_IN_ACTIONS_COST", "STATIC_FLUENTS_IN_ACTIONS_COST")),
)

CREDITS = Credits(
    name="nsplan",
    author="the nsplan authors",
    # No public address is published yet: the distribution's README is the reference.
    contact="see the nsplan README",
    website="see the nsplan README",
    license="MIT",
    short_description="Neuro-symbolic task planning with multi-level goal decomposition.",
    long_description=(
        "nsplan decomposes a goal into subgoals (an agenda, landmarks or a language model), "
        "plans each with a symbolic planner or Monte Carlo tree search over model samples, "
        "joins and validates the sub-plans."
    ),
)


def supported_kind() -> Any:
    """Build the ``ProblemKind`` nsplan supports (a new value: UP's kinds are mutable)."""
    kind = ProblemKind(version=LATEST_PROBLEM_KIND_VERSION)
    for group, features in _FEATURES:
        setter = getattr(kind, f"set_{group}")
        for feature in features:
            setter(feature)
    return kind


def unsupported_features(kind: Any) -> tuple[str, ...]:
    """Return the features of ``kind`` nsplan does not support, sorted (empty: supported).

    ``ProblemKind``'s own ``<=`` decides; the names are only for the message, so a kind of
    an older version compares by UP's rules and its extra features are named as they are.
    """
    supported = supported_kind()
    if kind <= supported:
        return ()
    extra = sorted(set(kind.features) - set(supported.features))
    return tuple(extra) or ("(a feature of another problem-kind version)",)


class NsplanKinds:
    """What both nsplan engines tell unified-planning about themselves: credits and kinds.

    A mixin placed before UP's ``Engine`` in each engine's bases, so the planner and the
    validator declare the same problem kinds from one place.
    """

    @staticmethod
    def get_credits(**kwargs: Any) -> Any:
        """Return the credits UP prints when the engine is chosen."""
        return CREDITS

    @staticmethod
    def supported_kind() -> Any:
        """Return the problem kind nsplan's PDDL reader takes (see the module doc)."""
        return supported_kind()

    @staticmethod
    def supports(problem_kind: Any) -> bool:
        """Tell whether nsplan takes problems of ``problem_kind``."""
        return not unsupported_features(problem_kind)
