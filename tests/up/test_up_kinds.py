"""Every problem feature the nsplan engines declare is tested; undeclared ones are refused.

Each case builds a small UP problem that has the feature (checked in ``problem.kind``, so the
case cannot drift away from what it claims to test), solves it with ``OneshotPlanner(name=
"nsplan")`` and has UP's own validator check the plan; costs are checked against UP's metric.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from unified_planning.engines import PlanGenerationResultStatus as UPStatus
from unified_planning.engines import SequentialPlanValidator, ValidationResultStatus
from unified_planning.exceptions import UPUsageError
from unified_planning.shortcuts import (
    BoolType,
    DurativeAction,
    EndTiming,
    Equals,
    Exists,
    Fluent,
    Forall,
    InstantaneousAction,
    Int,
    IntType,
    MinimizeActionCosts,
    MinimizeSequentialPlanLength,
    Not,
    Object,
    OneshotPlanner,
    Or,
    PlanValidator,
    Problem,
    UserType,
    Variable,
)

from nsplan.up import NsplanPlanner, NsplanValidator, supported_kind

LIGHT = UserType("Light")
LAMP = UserType("Lamp", LIGHT)
ON = Fluent("on", BoolType(), l=LIGHT)
WIRED = Fluent("wired", BoolType(), l=LIGHT)
SEEN = Fluent("seen", BoolType(), l=LIGHT)


def _problem(*actions: InstantaneousAction, lamps: int = 2) -> tuple[Problem, list[Object]]:
    """Return a problem with ``lamps`` lamps (Lamp is a Light), nothing on, and ``actions``."""
    problem = Problem("lights")
    for fluent in (ON, WIRED, SEEN):
        problem.add_fluent(fluent, default_initial_value=False)
    problem.add_actions(actions)
    objects = [Object(f"l{i}", LAMP) for i in range(lamps)]
    problem.add_objects(objects)
    return problem, objects


def _switch() -> InstantaneousAction:
    switch = InstantaneousAction("switch", l=LIGHT)
    switch.add_effect(ON(switch.l), True)
    return switch


def negative_conditions() -> Problem:
    switch = _switch()
    switch.add_precondition(Not(ON(switch.l)))
    problem, lamps = _problem(switch)
    problem.add_goal(ON(lamps[0]))
    return problem


def disjunctive_conditions() -> Problem:
    switch = _switch()
    switch.add_precondition(Or(WIRED(switch.l), SEEN(switch.l)))
    problem, lamps = _problem(switch)
    problem.set_initial_value(SEEN(lamps[1]), True)
    problem.add_goal(ON(lamps[1]))
    return problem


def equalities() -> Problem:
    copy = InstantaneousAction("copy", a=LIGHT, b=LIGHT)
    copy.add_precondition(Not(Equals(copy.a, copy.b)))
    copy.add_precondition(ON(copy.a))
    copy.add_effect(ON(copy.b), True)
    problem, lamps = _problem(copy)
    problem.set_initial_value(ON(lamps[0]), True)
    problem.add_goal(ON(lamps[1]))
    return problem


def existential_conditions() -> Problem:
    v = Variable("v", LIGHT)
    switch = _switch()
    switch.add_precondition(Exists(WIRED(v), v))
    problem, lamps = _problem(switch)
    problem.set_initial_value(WIRED(lamps[0]), True)
    problem.add_goal(ON(lamps[1]))
    return problem


def universal_conditions() -> Problem:
    v = Variable("v", LIGHT)
    report = InstantaneousAction("report", l=LIGHT)
    report.add_precondition(Forall(ON(v), v))
    report.add_effect(SEEN(report.l), True)
    problem, lamps = _problem(_switch(), report, lamps=3)
    problem.add_goal(SEEN(lamps[0]))
    return problem


def conditional_effects() -> Problem:
    switch = _switch()
    switch.add_effect(SEEN(switch.l), True, condition=WIRED(switch.l))
    problem, lamps = _problem(switch)
    problem.set_initial_value(WIRED(lamps[1]), True)
    problem.add_goal(SEEN(lamps[1]))
    return problem


def forall_effects() -> Problem:
    v = Variable("v", LIGHT)
    master = InstantaneousAction("master")
    master.add_effect(ON(v), True, forall=[v])
    problem, lamps = _problem(master, lamps=3)
    problem.add_goal(ON(lamps[2]))
    return problem


def static_fluents_in_boolean_assignments() -> Problem:
    wire = InstantaneousAction("wire", l=LIGHT)
    wire.add_effect(ON(wire.l), WIRED(wire.l))  # wired never changes: a static fluent
    problem, lamps = _problem(wire)
    problem.set_initial_value(WIRED(lamps[0]), True)
    problem.add_goal(ON(lamps[0]))
    return problem


def fluents_in_boolean_assignments() -> Problem:
    look = InstantaneousAction("look", l=LIGHT)
    look.add_effect(SEEN(look.l), ON(look.l))
    problem, lamps = _problem(_switch(), look)
    problem.add_goal(SEEN(lamps[1]))
    return problem


def actions_cost() -> Problem:
    switch, look = _switch(), InstantaneousAction("look", l=LIGHT)
    look.add_effect(SEEN(look.l), True)
    problem, lamps = _problem(switch, look)
    problem.add_goal(ON(lamps[0]))
    problem.add_goal(SEEN(lamps[1]))
    problem.add_quality_metric(MinimizeActionCosts({switch: Int(2), look: Int(5)}))
    return problem


def static_fluents_in_actions_cost() -> Problem:
    price = Fluent("price", IntType(), l=LIGHT)
    switch = _switch()
    problem, lamps = _problem(switch)
    problem.add_fluent(price, default_initial_value=3)
    problem.set_initial_value(price(lamps[1]), 7)
    problem.add_goal(ON(lamps[0]))
    problem.add_goal(ON(lamps[1]))
    problem.add_quality_metric(MinimizeActionCosts({switch: price(switch.l)}))
    return problem


def plan_length() -> Problem:
    problem, lamps = _problem(_switch())
    problem.add_goal(ON(lamps[0]))
    problem.add_quality_metric(MinimizeSequentialPlanLength())
    return problem


#: Feature -> a problem that has it.
CASES: dict[str, Callable[[], Problem]] = {
    "HIERARCHICAL_TYPING": negative_conditions,
    "NEGATIVE_CONDITIONS": negative_conditions,
    "DISJUNCTIVE_CONDITIONS": disjunctive_conditions,
    "EQUALITIES": equalities,
    "EXISTENTIAL_CONDITIONS": existential_conditions,
    "UNIVERSAL_CONDITIONS": universal_conditions,
    "CONDITIONAL_EFFECTS": conditional_effects,
    "FORALL_EFFECTS": forall_effects,
    "STATIC_FLUENTS_IN_BOOLEAN_ASSIGNMENTS": static_fluents_in_boolean_assignments,
    "FLUENTS_IN_BOOLEAN_ASSIGNMENTS": fluents_in_boolean_assignments,
    "ACTIONS_COST": actions_cost,
    "INT_NUMBERS_IN_ACTIONS_COST": actions_cost,
    "STATIC_FLUENTS_IN_ACTIONS_COST": static_fluents_in_actions_cost,
    "PLAN_LENGTH": plan_length,
}


#: UP 1.3.0 reports a boolean assignment of a static fluent's value as one of any fluent's
#: (its kind compares the value's fluent expressions with the set of static fluents, which
#: never match); the case still assigns a static fluent's value, which is what nsplan reads.
AS_UP_REPORTS = {"STATIC_FLUENTS_IN_BOOLEAN_ASSIGNMENTS": "FLUENTS_IN_BOOLEAN_ASSIGNMENTS"}


def test_every_declared_feature_has_a_case() -> None:
    """The declared kind and the cases here name the same features (plus the basics)."""
    declared = set(supported_kind().features)
    assert declared == set(CASES) | {"ACTION_BASED", "FLAT_TYPING"}


@pytest.mark.parametrize("feature", sorted(CASES))
def test_declared_feature_is_solved_and_validated(feature: str) -> None:
    """A problem with the feature is solved, UP accepts the plan, and the costs agree."""
    problem = CASES[feature]()
    assert AS_UP_REPORTS.get(feature, feature) in problem.kind.features
    if feature in AS_UP_REPORTS:
        assert WIRED in problem.get_static_fluents()
    assert NsplanPlanner.supports(problem.kind)
    with OneshotPlanner(name="nsplan") as planner:
        result = planner.solve(problem, timeout=30)
    assert result.status in (UPStatus.SOLVED_SATISFICING, UPStatus.SOLVED_OPTIMALLY)
    by_up = SequentialPlanValidator().validate(problem, result.plan)
    assert by_up.status is ValidationResultStatus.VALID, by_up.log_messages
    with PlanValidator(name="nsplan-validator") as validator:
        by_nsplan = validator.validate(problem, result.plan)
    assert by_nsplan.status is ValidationResultStatus.VALID
    assert by_nsplan.metric_evaluations == by_up.metric_evaluations


def numeric_fluent() -> Problem:
    """Return a problem with an integer fluent that an action increases."""
    count = Fluent("count", IntType())
    tick = InstantaneousAction("tick")
    tick.add_increase_effect(count, 1)
    problem = Problem("counter")
    problem.add_fluent(count, default_initial_value=0)
    problem.add_action(tick)
    problem.add_goal(count >= 2)  # type: ignore[operator]
    return problem


def durative() -> Problem:
    """Return a problem with a durative action."""
    light = Fluent("light", BoolType())
    turn = DurativeAction("turn")
    turn.set_fixed_duration(2)
    turn.add_effect(EndTiming(), light, True)
    problem = Problem("temporal")
    problem.add_fluent(light, default_initial_value=False)
    problem.add_action(turn)
    problem.add_goal(light)
    return problem


@pytest.mark.parametrize(
    ("build", "named"),
    [(numeric_fluent, "INT_FLUENTS"), (durative, "CONTINUOUS_TIME")],
    ids=["numeric", "durative"],
)
def test_unsupported_kind_is_unsupported_problem_with_one_message(
    build: Callable[[], Problem], named: str
) -> None:
    """UP warns (the engine was named), then the result is UNSUPPORTED_PROBLEM, said once."""
    problem = build()
    assert not NsplanPlanner.supports(problem.kind)
    with OneshotPlanner(name="nsplan") as planner:
        with pytest.warns(UserWarning, match="cannot establish whether nsplan"):
            result = planner.solve(problem, timeout=10)
    assert result.status is UPStatus.UNSUPPORTED_PROBLEM and result.plan is None
    (message,) = result.log_messages
    assert message.message.startswith("nsplan does not support problems with")
    assert named in message.message


def test_unsupported_kind_raises_with_checks_on() -> None:
    """With UP's checks as errors, UP itself refuses the problem before nsplan sees it."""
    with OneshotPlanner(name="nsplan") as planner:
        planner.error_on_failed_checks = True
        with pytest.raises(UPUsageError, match="cannot establish whether nsplan"):
            planner.solve(numeric_fluent())


def test_unsupported_kind_is_unknown_to_the_validator() -> None:
    """The validator cannot tell for a kind it does not read: UNKNOWN, reason in the log."""
    problem = numeric_fluent()
    assert not NsplanValidator.supports(problem.kind)
    from unified_planning.plans import SequentialPlan

    with PlanValidator(name="nsplan-validator") as validator:
        with pytest.warns(UserWarning):
            verdict = validator.validate(problem, SequentialPlan([]))
    assert verdict.status is ValidationResultStatus.UNKNOWN
    assert "INT_FLUENTS" in verdict.log_messages[0].message


def _quantified_goal() -> Problem:
    v = Variable("v", LIGHT)
    problem, _ = _problem(_switch(), lamps=2)
    problem.add_goal(Forall(ON(v), v))
    return problem


def test_quantified_goal_is_refused_by_the_planner_and_judged_by_the_validator() -> None:
    """``forall`` in a goal: the kind is supported (UP's kind cannot tell a goal's
    quantifier from a precondition's), but nsplan's methods plan for goal literals, so the
    planner refuses it in one message, while the validator, which reads it, judges plans."""
    from unified_planning.plans import ActionInstance, SequentialPlan

    problem = _quantified_goal()
    with OneshotPlanner(name="nsplan") as planner:
        result = planner.solve(problem, timeout=30)
    assert result.status is UPStatus.UNSUPPORTED_PROBLEM
    (message,) = result.log_messages
    assert "conjunctions of literals" in message.message
    switch = problem.action("switch")
    lamps = [problem.object("l0"), problem.object("l1")]
    with PlanValidator(name="nsplan-validator") as validator:
        half = validator.validate(problem, SequentialPlan([ActionInstance(switch, (lamps[0],))]))
        full = validator.validate(
            problem, SequentialPlan([ActionInstance(switch, (lamp,)) for lamp in lamps])
        )
    assert half.status is ValidationResultStatus.INVALID
    assert full.status is ValidationResultStatus.VALID


def test_choice_by_kind_passes_over_nsplan() -> None:
    """UP's factory, choosing an engine by kind, finds nsplan unable for a numeric problem."""
    from unified_planning.exceptions import UPNoSuitableEngineAvailableException

    with pytest.raises(UPNoSuitableEngineAvailableException, match=r"\| nsplan +\|[^\n]*False"):
        OneshotPlanner(problem_kind=numeric_fluent().kind)
