"""Sweep configuration: sizes, method specs, presets and the item configuration hash."""

from __future__ import annotations

import pytest

from nsplan.bench import BenchConfig, MethodSpec, parse_methods, parse_n_range
from nsplan.errors import ConfigError


def test_n_ranges_and_lists_mix() -> None:
    """`2..4,8` is 2, 3, 4 and 8, sorted and without repeats."""
    assert parse_n_range("2..4,8") == (2, 3, 4, 8)
    assert parse_n_range("5") == (5,)
    assert parse_n_range("3-5,4") == (3, 4, 5)


@pytest.mark.parametrize("text", ["", "a..b", "5..2", "0", "2..999", "2,,x"])
def test_bad_n_ranges_are_config_errors(text: str) -> None:
    """An unparsable or out-of-range size list is a clear error, not a crash."""
    with pytest.raises(ConfigError):
        parse_n_range(text)


def test_method_labels_are_canonical() -> None:
    """Parameters are sorted, so one method has one label whatever the spelling."""
    assert MethodSpec.parse("mcts: ns=3").label == "mcts:ns=3"
    assert MethodSpec.parse("mcts:temperature=0.7,ns=3").label == "mcts:ns=3,temperature=0.7"
    specs = parse_methods("cot,fd,mcts:ns=3,mcts:ns=4,mcts:ns=5,iterations=50")
    assert [s.label for s in specs] == [
        "cot",
        "fd",
        "mcts:ns=3",
        "mcts:ns=4",
        "mcts:iterations=50,ns=5",
    ]


@pytest.mark.parametrize("text", ["Fd", "fd:alias", "mcts:ns=3,ns=4", "fd,fd", "sym bolic"])
def test_bad_methods_are_config_errors(text: str) -> None:
    """A malformed spec or a repeated method is refused with a message."""
    with pytest.raises(ConfigError):
        parse_methods(text)


def test_items_cover_domains_sizes_problems_methods_in_order() -> None:
    """Every (domain, n, problem, method) is one item, in a fixed order, keys unique."""
    config = BenchConfig.build(
        domains="gripper-new,blocksworld-new", ns="2..3", problems=2, methods="fd,symbolic"
    )
    items = config.items()
    # blocksworld-new starts at n = 2 too (its generator's minimum); both sizes are kept.
    assert len(items) == 2 * 2 * 2 * 2
    assert items[0].key == "gripper-new/n02/i000/fd"
    assert items[1].key == "gripper-new/n02/i000/symbolic"
    assert len({i.key for i in items}) == len(items)


def test_preset_paper_uses_each_domains_sweep() -> None:
    """`--preset paper` is the paper's three domains at their sizes, 30 problems, 7 methods."""
    config = BenchConfig.build(domains=None, ns=None, problems=None, methods=None, preset="paper")
    assert config.problems == 30
    assert config.sizes("blocksworld-new") == tuple(range(3, 11))
    assert config.sizes("gripper-new") == tuple(range(2, 11))
    assert len(config.methods) == 7
    assert len(config.items()) == 30 * 7 * (8 + 9 + 9)


def test_item_config_hash_ignores_the_item_set() -> None:
    """More problems or methods keep the hash; another model or time limit changes it."""
    a = BenchConfig.build(domains="gripper-new", ns="2", problems=1, methods="fd")
    b = BenchConfig.build(domains="gripper-new,barman-new", ns="2..5", problems=9, methods="fd,cot")
    c = BenchConfig.build(domains="gripper-new", ns="2", problems=1, methods="fd", time_limit_s=5.0)
    assert a.config_hash == b.config_hash != c.config_hash


@pytest.mark.parametrize(
    "kwargs",
    [
        {"domains": "nosuch"},
        {"problems": 0},
        {"time_limit_s": float("inf")},
        {"time_limit_s": 1e10},
        {"memory_mb": 1},
        {"seed": -1},
    ],
)
def test_bad_configurations_are_refused(kwargs: dict[str, object]) -> None:
    """Unknown domains and out-of-range limits are ConfigErrors naming the option."""
    base: dict[str, object] = {"domains": "gripper-new", "ns": "2", "problems": 1, "methods": "fd"}
    base.update(kwargs)
    with pytest.raises(ConfigError):
        BenchConfig.build(**base)  # type: ignore[arg-type]
