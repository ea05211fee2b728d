"""Regenerate the shipped formulation and CoT examples (src/nsplan/prompts/examples/).

Output is deterministic; tests/baselines/test_cot.py checks the shipped files.
"""

import json
import pathlib
import time

from nsplan.baselines.cot import build_cot_example
from nsplan.domains import DOMAINS, get_domain
from nsplan.formulation.examples import FormulationExample
from nsplan.pddl import parse_task
from nsplan.planners import Budget, make_planner

fd = make_planner("fd", alias="seq-opt-lmcut")
for name in sorted(DOMAINS):
    D = get_domain(name)
    n = 1 if "barman" in name else max(D.min_n, 2)
    p = D.generate(n=n, seed=99, index=0)
    # Shown in nsplan's writer layout, the layout the problem grammar enforces.
    canonical = parse_task(D.domain_pddl, p.problem_pddl).problem_pddl()
    ex = FormulationExample(
        domain=D.pddl_domain_name,
        scene=p.scene_text,
        goal=p.goal_text,
        problem_pddl=canonical,
        objects=p.objects,
        source=f"examples/{name}/formulation.json: generated {p.name} (n={n}, seed=99, index=0)",
    )
    d = pathlib.Path(f"src/nsplan/prompts/examples/{name}")
    d.mkdir(parents=True, exist_ok=True)
    (d / "formulation.json").write_text(json.dumps(ex.to_record(), indent=2) + "\n")
    import re

    seen = {re.sub(r"problem \S+", "", p.problem_pddl)}
    seed = 100
    for i in (1, 2, 3):
        while True:
            seed += 1
            q = D.generate(n=n + (i >= 2 and "blocks" in name), seed=seed, index=0)
            assert seed < 400
            k = re.sub(r"problem \S+", "", q.problem_pddl)
            if k not in seen:
                seen.add(k)
                break
        task = parse_task(D.domain_pddl, q.problem_pddl)
        t = time.time()
        r = fd.solve(task, Budget(time_s=60))
        assert r.solved, (name, i, r.status)
        c = build_cot_example(
            task,
            r.plan,
            f"examples/{name}/cot-{i}.json: generated {q.name}, "
            f"plan by fd seq-opt-lmcut (optimal, {len(r.plan)} steps)",
        )
        (d / f"cot-{i}.json").write_text(json.dumps(c.to_record(), indent=2) + "\n")
        print(name, i, len(r.plan), round(time.time() - t, 1), len(c.reasoning))
