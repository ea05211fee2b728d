"""Registering the nsplan engines with UP's factory: idempotent, explicit, ``.uprc`` too."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from unified_planning.environment import Environment

import nsplan.up
from nsplan.errors import ConfigError


def test_register_is_idempotent_on_a_fresh_environment() -> None:
    """Twice ``register(env)``: both engines once, under their names, in that environment."""
    env = Environment()
    env.credits_stream = None
    nsplan.up.register(env)
    nsplan.up.register(env)
    names = [name for name in env.factory.engines if name.startswith("nsplan")]
    assert names == ["nsplan", "nsplan-validator"]
    assert env.factory.preference_list.count("nsplan") == 1
    with env.factory.OneshotPlanner(name="nsplan") as planner:
        assert planner.name == "nsplan (symbolic:decomposer=agenda)"


def test_a_name_held_by_another_engine_is_not_replaced() -> None:
    """``nsplan`` already naming UP's own validator is a ConfigError naming that class."""
    env = Environment()
    env.factory.add_engine(
        "nsplan", "unified_planning.engines.plan_validator", "SequentialPlanValidator"
    )
    with pytest.raises(
        ConfigError, match="already has an engine 'nsplan'.*SequentialPlanValidator"
    ):
        nsplan.up.register(env)


_PROBE = """
import unified_planning.environment as up_environment
built = []
original = up_environment.Environment.__init__
def counting(self):
    built.append(self)
    original(self)
up_environment.Environment.__init__ = counting
env = up_environment.get_environment()
import nsplan.up
assert up_environment.get_environment() is env
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import OneshotPlanner, PlanValidator
env.credits_stream = None
problem = PDDLReader().parse_problem({domain!r}, {problem!r})
with OneshotPlanner(name="nsplan") as planner:
    plan = planner.solve(problem, timeout=60).plan
with PlanValidator(name="nsplan-validator") as validator:
    print(len(built), validator.validate(problem, plan).status.name)
"""

_UPRC = """\
[engine nsplan]
module_name: nsplan.up.planner
class_name: NsplanPlanner

[engine nsplan-validator]
module_name: nsplan.up.validator
class_name: NsplanValidator
"""


@pytest.mark.slow
def test_uprc_names_the_engines_without_a_second_environment(tmp_path: Path) -> None:
    """A ``.uprc`` naming both engines: UP imports nsplan while it builds its default
    environment, and that import must not make UP build another (counted in a fresh
    interpreter, with HOME and the working folder in ``tmp_path``)."""
    data = Path(__file__).parents[1] / "data" / "ipc" / "gripper"
    (tmp_path / ".uprc").write_text(_UPRC, encoding="utf-8")
    script = tmp_path / "probe.py"
    probe = _PROBE.format(domain=str(data / "domain.pddl"), problem=str(data / "prob01.pddl"))
    script.write_text(textwrap.dedent(probe), encoding="utf-8")
    env = {**os.environ, "HOME": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["1", "VALID"]
