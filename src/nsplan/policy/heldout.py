"""What the policy must never be trained on, and what the shipped adapters were trained on.

"Held out" is decided by content (``nsplan.model.problem_hash``), never by seed: generated
problems of different seeds can be the same problem (Blocksworld-new at n = 2 has only two,
and at n = 3 twelve of seed 0's 23 distinct problems are also seed 1000's).

The evaluation set is explicit: problems ``0 .. EVAL_COUNT - 1`` of seed ``EVAL_SEED``
(``nsplan bench``'s default, the paper's 30 per size) of the three paper domains at sizes
``EVAL_NS`` (the sweep's n = 2..10; Blocksworld-new's sweep starts at 3, but the policy's
evaluation also runs its n = 2), plus their sub-problems: the (state, subgoal) pairs the
agenda pipeline hands its subgoal planner (``nsplan.policy.data.subproblems``), hashed with
``content_hash``. Sub-problems cost seconds per problem at the larger sizes (about an hour
for all 810 problems on one core), so they are computed for the sizes a training set uses
only: n counts objects that are somewhere in every reachable state (blocks, balls, shots =
n + 1), so a state fixes its size and a sub-problem of size n can only equal one of size n.

The first shipped adapter's (v1, ``smollm2-plan-v1``) training set is known by its recipe
(``SHIPPED_*`` below, the ``nsplan policy data`` defaults it was made with; its examples
file is not in the repo), so its problems can be regenerated and their hashes compared with
what an evaluation runs; ``shipped_training_*`` name v1's. Later adapters say what they
trained on themselves (``adapter_training_hashes``: the folder's ``trained.json.gz``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "EVAL_COUNT",
    "EVAL_DOMAINS",
    "EVAL_NS",
    "EVAL_SEED",
    "SHIPPED_PROBLEMS",
    "SHIPPED_SECONDARY",
    "SHIPPED_SEED",
    "SHIPPED_SIZES",
    "HeldOut",
    "distinct_heldout",
    "evaluation_heldout",
    "evaluation_items",
    "evaluation_problem_hashes",
    "TRAINED_FILE",
    "adapter_training_hashes",
    "all_shipped_training_hashes",
    "examples_training_hashes",
    "training_record",
    "write_training_record",
    "shipped_training_items",
    "shipped_training_hashes",
    "shipped_training_subproblem_hashes",
    "subproblem_hashes",
]

#: The sweep's and the evaluation's seed (``nsplan bench``'s default).
EVAL_SEED = 0
#: Problems per domain and size in the evaluation set (the paper's ``PAPER_COUNT``).
EVAL_COUNT = 30
#: The paper's three domains.
EVAL_DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")
#: The sweep's sizes (and Blocksworld-new's n = 2, which the policy's evaluation runs).
EVAL_NS = tuple(range(2, 11))

#: Plan-task problems per size and domain of v1's training set (``nsplan policy data``).
SHIPPED_PROBLEMS = {"blocksworld-new": 40, "gripper-new": 40, "barman-new": 25}
#: Its sizes, secondary-task problems per size and first seed.
SHIPPED_SIZES = tuple(range(2, 8))
SHIPPED_SECONDARY = 8
SHIPPED_SEED = 1000

#: An adapter folder's record of what it was trained on (``write_training_record``).
TRAINED_FILE = "trained.json.gz"

#: One generated problem: domain, size, seed, index (``training_items`` without the tasks).
Problem = tuple[str, int, int, int]


@dataclass(frozen=True, slots=True)
class HeldOut:
    """Content hashes training must not contain: whole problems and (state, subgoal) pairs.

    ``sub_sizes`` says for which sizes the sub-problems were computed (module docstring).
    """

    problems: frozenset[str]
    subproblems: frozenset[str]
    sub_sizes: tuple[int, ...]

    def holds_content(self, digest: str) -> bool:
        """Tell whether a (state, goal) pair with this hash is held out, as problem or sub.

        A training problem can equal an evaluation sub-problem (a reached state and the
        rest of the goal), so whole problems are checked against both sets too.
        """
        return digest in self.problems or digest in self.subproblems


def evaluation_items(
    domains: Sequence[str] = EVAL_DOMAINS, ns: Sequence[int] = EVAL_NS
) -> list[Problem]:
    """List the evaluation problems as (domain, n, seed, index)."""
    return [(d, n, EVAL_SEED, i) for d in domains for n in ns for i in range(EVAL_COUNT)]


def _problem_hashes(items: Iterable[Problem]) -> frozenset[str]:
    from nsplan.model import problem_hash
    from nsplan.policy.data import load_generated

    return frozenset(problem_hash(load_generated(*item)) for item in items)


def evaluation_problem_hashes() -> frozenset[str]:
    """Return the problem hashes of the whole evaluation set (about 3 s)."""
    return _problem_hashes(evaluation_items())


def _subs_of(item: Problem) -> tuple[str, ...]:
    from nsplan.model import content_hash
    from nsplan.planners import Budget
    from nsplan.policy.data import SUBPROBLEM_TIME_S, load_generated, subproblems

    task = load_generated(*item)
    return tuple(
        content_hash(sub.domain_name, sub.init, sub.goal)
        for sub, _ in subproblems(task, Budget(time_s=SUBPROBLEM_TIME_S))
    )


def subproblem_hashes(items: Sequence[Problem], jobs: int = 1) -> frozenset[str]:
    """Return the content hashes of the sub-problems of ``items`` (one problem of each hash)."""
    from nsplan.model import problem_hash
    from nsplan.policy.data import load_generated

    seen: set[str] = set()
    distinct = []
    for item in items:  # equal problems have equal sub-problems: decompose each once
        digest = problem_hash(load_generated(*item))
        if digest not in seen:
            seen.add(digest)
            distinct.append(item)
    return frozenset(h for hashes in _map_subs(distinct, jobs) for h in hashes)


def _map_subs(items: Sequence[Problem], jobs: int) -> Iterator[tuple[str, ...]]:
    if jobs <= 1:
        yield from (_subs_of(item) for item in items)
        return
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        yield from pool.imap(_subs_of, items, chunksize=1)


def evaluation_heldout(
    sub_sizes: Sequence[int] = (), sub_domains: Sequence[str] = EVAL_DOMAINS, jobs: int = 1
) -> HeldOut:
    """Return the evaluation set's hashes, with the sub-problems of some sizes and domains.

    A training set needs the sub-problems of its own sizes and domains only: a sub-problem's
    hash names its domain, and its state fixes its size (module docstring).
    """
    sizes = tuple(sorted(set(sub_sizes) & set(EVAL_NS)))
    domains = tuple(d for d in EVAL_DOMAINS if d in sub_domains)
    items = evaluation_items(domains, sizes)
    return HeldOut(
        problems=evaluation_problem_hashes(),
        subproblems=subproblem_hashes(items, jobs) if items else frozenset(),
        sub_sizes=sizes,
    )


def shipped_training_items() -> list[Problem]:
    """List the problems v1's examples were made of (domain, n, seed, index).

    Its decomposition and formulation problems are the first ``SHIPPED_SECONDARY`` of each
    size, a subset of the plan problems, so the plan problems are all of them.
    """
    from nsplan.policy.data import training_items

    items = training_items(SHIPPED_PROBLEMS, SHIPPED_SIZES, SHIPPED_SECONDARY, seed=SHIPPED_SEED)
    return sorted({item[:4] for item in items})


def shipped_training_hashes() -> frozenset[str]:
    """Return the problem hashes of v1's training problems (about 2 s)."""
    return _problem_hashes(shipped_training_items())


def shipped_training_subproblem_hashes(domain: str, n: int, jobs: int = 1) -> frozenset[str]:
    """Return the (agenda) sub-problem hashes of v1's training problems of one size.

    Seconds to minutes per size (Barman-new n = 6: about 25 problems x 6 s), so it is asked
    for one size at a time, when sub-problems of that size are evaluated.
    """
    items = [item for item in shipped_training_items() if item[0] == domain and item[1] == n]
    return subproblem_hashes(items, jobs) if items else frozenset()


def distinct_heldout(
    domain: str, n: int, count: int, exclude: frozenset[str], *, scan: int = 200
) -> list[tuple[int, str]]:
    """Pick the first ``count`` seed-0 problems of distinct content not in ``exclude``.

    Walks indices ``0 .. scan - 1`` and returns (index, problem hash) pairs; fewer than
    ``count`` when the generator has fewer such problems there (Blocksworld-new at n = 2
    has two problems in all, both trained on).
    """
    from nsplan.model import problem_hash
    from nsplan.policy.data import load_generated

    seen: set[str] = set()
    out: list[tuple[int, str]] = []
    for index in range(scan):
        if len(out) >= count:
            break
        digest = problem_hash(load_generated(domain, n, EVAL_SEED, index))
        if digest in seen or digest in exclude:
            continue
        seen.add(digest)
        out.append((index, digest))
    return out


def examples_training_hashes(
    path: Path, sha256: str | None = None
) -> tuple[frozenset[str], frozenset[str]]:
    """Return what an examples file trains on: its problems' hashes and its examples' contents.

    The problems are regenerated from each example's (domain, n, seed, index) and hashed, so
    an evaluation problem equal to any training problem is excluded, whatever part of it the
    file holds; the contents are the (sub-)problem hashes the examples carry (every suffix
    of a target plan has its own). ``sha256`` (an adapter manifest's ``examples_sha256``)
    must match the file, so the check is made against the very file the adapter saw.
    """
    from nsplan.errors import ConfigError
    from nsplan.llm.adapter import file_sha256
    from nsplan.policy.example_file import read_examples

    if sha256 is not None and file_sha256(path) != sha256:
        raise ConfigError(
            f"{path} is not the examples file the adapter was trained on (sha256 "
            f"{file_sha256(path)[:12]}, the manifest says {sha256[:12]})"
        )
    examples = read_examples(path)
    items = sorted({(ex.domain, ex.n, ex.seed, ex.index) for ex in examples})
    contents = frozenset(ex.content for ex in examples if ex.content)
    return _problem_hashes(items), contents


def training_record(examples: Path) -> bytes:
    """Return ``TRAINED_FILE``'s bytes for ``examples``: what it trains on, as gzip JSON.

    Reads the whole examples file, so a file that cannot be read is refused here
    (``ConfigError``), before an export has written anything.
    """
    import gzip
    import json

    problems, contents = examples_training_hashes(examples)
    record = {"problems": sorted(problems), "contents": sorted(contents)}
    return gzip.compress(json.dumps(record, sort_keys=True).encode(), mtime=0)


def write_training_record(folder: Path, record: bytes) -> str:
    """Write ``folder/TRAINED_FILE`` (``training_record``'s bytes); return its SHA-256.

    An evaluation holds these out (``adapter_training_hashes``) without the examples file,
    which is too large to ship; the adapter's manifest records this file's hash.
    """
    from nsplan.llm.adapter import file_sha256

    path = folder / TRAINED_FILE
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(record)
    tmp.replace(path)
    return file_sha256(path)


def adapter_training_hashes(folder: Path) -> tuple[frozenset[str], frozenset[str]] | None:
    """Return what an adapter folder says it was trained on, None if it does not say.

    ``nsplan policy train`` (and ``export --examples``) write ``trained.json.gz``, the
    problem and content hashes of the examples file, with its SHA-256 in the manifest; a
    file that does not match the manifest is refused. v1 predates the file: its training
    set is known by its recipe (``shipped_training_hashes``).
    """
    import gzip
    import json

    from nsplan.errors import ConfigError
    from nsplan.llm.adapter import file_sha256

    path = folder / TRAINED_FILE
    if not path.is_file():
        return None
    expected = json.loads((folder / "manifest.json").read_text("utf-8")).get("trained_sha256")
    if file_sha256(path) != expected:
        raise ConfigError(f"{path} does not match its adapter's manifest")
    record = json.loads(gzip.decompress(path.read_bytes()))
    return frozenset(record["problems"]), frozenset(record["contents"])


def all_shipped_training_hashes() -> tuple[frozenset[str], frozenset[str]]:
    """Return what every shipped adapter trained on: problem hashes and (sub-)problem contents.

    v1 by its recipe (its problems here; its sub-problems per size come from
    ``shipped_training_subproblem_hashes``), the others by their ``trained.json.gz``: one
    union, so every configuration of an evaluation runs on the same held-out problems.
    """
    from nsplan.llm.adapter import shipped_adapter_dir, shipped_adapters

    problems, contents = shipped_training_hashes(), frozenset[str]()
    for name in shipped_adapters():
        trained = adapter_training_hashes(shipped_adapter_dir(name))
        if trained is not None:
            problems, contents = problems | trained[0], contents | trained[1]
    return problems, contents
