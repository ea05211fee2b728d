"""Classic barman (IPC-2011, STRIPS): the IPC domain text with Barman-new's problems.

The domain text is the IPC-2011 file verbatim, so real IPC problems (``pfile01-001``) run
against it. The paper's Barman-new setting (n cocktails, n + 1 shots, three ingredients)
is the shape of the smallest IPC-2011 problems, and Barman-new keeps the IPC predicate and
action names, so this domain reuses Barman-new's generator and witness unchanged: the two
differ only in the domain text, which makes it a control for that text.
"""

from __future__ import annotations

from nsplan.domains import barman_new
from nsplan.domains.base import BenchmarkDomain

NAME = "barman"

DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Barman (IPC-2011)",
    description=(
        "The classic IPC-2011 barman domain text, with n cocktails, n+1 shots, 3 ingredients."
    ),
    pddl_file="barman.pddl",
    pddl_domain_name="barman",
    min_n=1,
    sweep_ns=tuple(range(2, 11)),
    in_paper_sweep=False,
    optimal_max_n=2,
    build=barman_new.build,
    witness=barman_new.witness,
)
