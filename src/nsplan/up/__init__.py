"""nsplan as a unified-planning engine: ``OneshotPlanner(name="nsplan")``, ``PlanValidator``.

::

    import nsplan.up  # registers "nsplan" and "nsplan-validator" with UP's default environment
    from unified_planning.shortcuts import OneshotPlanner, PlanValidator

    with OneshotPlanner(name="nsplan", params={"method": "fd"}) as planner:
        result = planner.solve(problem, timeout=60)
    with PlanValidator(name="nsplan-validator") as validator:
        validator.validate(problem, result.plan)

Importing this package registers both engines with UP's default environment: a side effect
on purpose, and the one piece of global state nsplan keeps, because UP's engine factory is
global by design and has no discovery of installed engines. ``register(environment)`` adds
them to another environment; it is idempotent. A ``.uprc`` (or ``up.ini``) may name them
instead (``[engine nsplan]``, ``module_name: nsplan.up.planner``, ``class_name:
NsplanPlanner``; ``[engine nsplan-validator]``, ``nsplan.up.validator``,
``NsplanValidator``): UP then imports this package while it builds its default environment,
and the import leaves that environment to the file (registering then would make UP build a
second default environment and discard one).

Two engines, not one class in both operation modes: the planner takes a method, a model
and a seed, the validator nothing, and a validator that accepted ``method`` would accept
an option that means nothing to it. The planner's parameters are ``NsplanPlanner``'s; the
problem kinds both take are ``nsplan.up.capabilities``'s.
"""

from __future__ import annotations

import sys
from typing import Any

import unified_planning.environment as up_environment
from unified_planning.engines.factory import Factory

from nsplan.errors import ConfigError
from nsplan.up.capabilities import supported_kind, unsupported_features
from nsplan.up.convert import Translation, translate
from nsplan.up.planner import DEFAULT_METHOD, NsplanPlanner
from nsplan.up.validator import NsplanValidator

__all__ = [
    "DEFAULT_METHOD",
    "ENGINES",
    "NsplanPlanner",
    "NsplanValidator",
    "Translation",
    "register",
    "supported_kind",
    "translate",
    "unsupported_features",
]

#: The engines ``register`` adds: UP name, module, class.
ENGINES: tuple[tuple[str, str, str], ...] = (
    ("nsplan", "nsplan.up.planner", "NsplanPlanner"),
    ("nsplan-validator", "nsplan.up.validator", "NsplanValidator"),
)
_CLASSES = {"NsplanPlanner": NsplanPlanner, "NsplanValidator": NsplanValidator}


def register(environment: Any = None) -> None:
    """Add the nsplan engines to ``environment``'s factory (default: UP's default one).

    Idempotent: an engine already registered under its name with nsplan's class is left as
    it is, so importing this package and calling ``register()`` again changes nothing. A
    name held by another engine is a ``ConfigError``: replacing it would change what code
    that asks for that name runs.
    """
    factory = up_environment.get_environment(environment).factory
    for name, module, class_name in ENGINES:
        if name in factory.engines:
            held = factory.engine(name)
            if held is not _CLASSES[class_name]:
                owner = f"{held.__module__}.{held.__qualname__}"
                raise ConfigError(f"unified-planning already has an engine {name!r} ({owner})")
            continue
        factory.add_engine(name, module, class_name)


def _building_default_environment() -> bool:
    """Tell whether UP is building its default environment now (importing a ``.uprc``'s engines).

    Read from the call stack, because UP offers no flag: asking for the default environment
    from inside its construction would build a second one.
    """
    if up_environment.GLOBAL_ENVIRONMENT is not None:
        return False
    frame = sys._getframe(1)
    setup = Factory.__init__.__code__
    while frame is not None:
        if frame.f_code is setup:
            return True
        frame = frame.f_back  # type: ignore[assignment]
    return False


if not _building_default_environment():
    register()
