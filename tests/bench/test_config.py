"""Sweep configuration: sizes, method specs, presets and the item configuration hash."""

from __future__ import annotations

import pytest

from nsplan.bench import BenchConfig, parse_methods, parse_n_range
from nsplan.errors import ConfigError
from nsplan.pipeline.methods import resolve_method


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
    assert resolve_method("mcts: ns=3").label == "mcts:ns=3"
    assert resolve_method("mcts:temperature=0.7,ns=3").label == "mcts:ns=3,temperature=0.7"
    assert resolve_method("mcts:max_depth=1").label == "mcts:max-depth=1"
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


def test_a_work_item_carries_its_resolved_method_to_the_worker(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The method is resolved once, when the sweep is configured: the worker's copy comes
    from the item's record, and no spec text is read again on the way."""
    import nsplan.pipeline.methods as methods
    from nsplan.bench import WorkItem

    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=1, methods="mcts:ns=3,fd:alias=lama-first"
    )
    items = config.items()

    def no_second_parse(spec: str) -> None:
        raise AssertionError(f"{spec!r} parsed again")

    monkeypatch.setattr(methods, "parse_method_spec", no_second_parse)
    again = [WorkItem.from_record(item.to_record()) for item in items]
    assert again == list(items)
    assert [i.method.params["ns"] for i in again if i.method.name == "mcts"] == [3]
    assert again[0].method.uses_model and not again[1].method.uses_model


def test_the_adapter_is_hashed_once_per_sweep(monkeypatch: pytest.MonkeyPatch) -> None:
    """The model spec and its adapter identity are resolved when the config is made;
    listing the items, the record and the hash reuse them."""
    import nsplan.llm.spec as spec

    calls: list[str | None] = []
    real = spec.adapter_identity

    def counting(text: str | None) -> str | None:
        calls.append(text)
        return real(text)

    monkeypatch.setattr(spec, "adapter_identity", counting)
    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=2, methods="mcts", llm="embedded"
    )
    config.items(), config.items(), config.to_record(), config.config_hash
    assert calls == ["embedded"]
    assert all(i.llm_adapter == config.llm_adapter for i in config.items())
    assert config.llm_adapter is not None and "@" in config.llm_adapter


def test_a_flag_that_does_not_apply_to_the_method_is_refused() -> None:
    """``--max-depth`` on ``--method fd`` names the flag and the method, as before."""
    with pytest.raises(ConfigError, match="--max-depth does not apply to --method fd"):
        resolve_method("fd", flags={"max_depth": 1, "ns": None})
    assert resolve_method("mcts", flags={"ns": 4, "alias": None}).label == "mcts:ns=4"


def test_an_unknown_fast_downward_alias_is_refused_by_the_registry() -> None:
    """The registry checks aliases: every entry point refuses one before any run."""
    with pytest.raises(ConfigError, match="alias must be one of"):
        resolve_method("fd:alias=nosuch")
    with pytest.raises(ConfigError, match="alias must be one of"):
        parse_methods("symbolic:alias=nosuch")
