"""``nsplan llm`` through ``main(argv)``: info, complete, cache; exit codes; shared options."""

from __future__ import annotations

import argparse
import io
import json
from collections.abc import Callable
from pathlib import Path

import pytest

from llm.llm_stub import StubServer
from nsplan.cli import main
from nsplan.cli.llm_cmd import add_llm_arguments, cache_path, model_from_args
from nsplan.llm import CachedModel, CacheMode, LLMRequest
from nsplan.llm.embedded import EmbeddedModel


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.embedded
def test_complete_twice_second_from_cache_without_loading(
    tmp_cache: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The second identical `llm complete` is answered from the cache and never loads the model."""
    # One llama.cpp thread: two wait on each other on a busy 2-core machine (see conftest).
    argv = ["llm", "complete", "--raw", "The capital of France is", "--temperature", "0"]
    argv += ["--llm", "embedded?threads=1"]
    argv += ["--max-tokens", "6", "--cache", tmp_cache]
    code, out, err = _run(*argv)
    assert code == 0, err
    assert "=== sample 0" in out and "--- tokens" in out and "0/1 samples from cache" in out

    def no_load(self: EmbeddedModel) -> None:
        raise AssertionError("the model was loaded for a cache hit")

    monkeypatch.setattr(EmbeddedModel, "_load", no_load)
    code, again, err = _run(*argv)
    assert code == 0, err
    assert "from cache" in again and "1/1 samples from cache" in again
    assert again.split("usage:")[0].replace(", from cache", "") == out.split("usage:")[0]
    code, _, _ = _run(*argv, "--cache-mode", "replay")
    assert code == 0
    code, _, err = _run(
        "llm", "complete", "unseen", "--cache", tmp_cache, "--cache-mode", "replay",
        "--llm", "embedded?threads=1",
    )  # fmt: skip
    assert code == 3 and "replay-only" in err


@pytest.mark.embedded
def test_complete_json_and_info_json(tmp_cache: str) -> None:
    """--json prints the completion and the model description as JSON."""
    code, out, err = _run(
        "llm", "complete", "Say hi.", "-n", "2", "--max-tokens", "4", "--seed", "3",
        "--cache", tmp_cache, "--json", "--llm", "embedded?threads=1",
    )  # fmt: skip
    assert code == 0, err
    data = json.loads(out)
    assert len(data["samples"]) == 2 and data["fallbacks"] == []
    assert all(len(s["tokens"]) >= 1 for s in data["samples"])
    code, out, err = _run("llm", "info", "--json", "--llm", "embedded?threads=1")
    assert code == 0, err
    info = json.loads(out)
    assert info["backend"] == "embedded" and info["supports_logprobs"] is True
    assert info["context_size"] == 4096


def test_openai_backend_from_the_command_line(stub: Callable[..., StubServer]) -> None:
    """--llm openai:MODEL --llm-base-url URL reaches the server and reports fallbacks."""
    server = stub(refuse_n=True)
    code, out, err = _run(
        "llm", "complete", "Plan.", "--llm", "openai:stub-model", "--llm-base-url", server.url,
        "-n", "2", "--cache-mode", "off",
    )  # fmt: skip
    assert code == 0, err
    assert "=== sample 1" in out and "fallbacks: n_separate_requests" in out
    code, out, err = _run(
        "llm", "info", "--llm", "openai:stub-model?probe=1", "--llm-base-url", server.url
    )
    assert code == 0, err
    assert "n > 1:" in out and "no" in out.split("n > 1:")[1].splitlines()[0]


def test_cache_stats_export_clear(
    tmp_cache: str, stub: Callable[..., StubServer], tmp_path: Path
) -> None:
    """stats counts entries, export writes JSON lines, clear removes them."""
    server = stub()
    base = ["--llm", "openai:stub-model", "--llm-base-url", server.url, "--cache", tmp_cache]
    assert _run("llm", "complete", "Plan.", "-n", "3", *base)[0] == 0
    code, out, _ = _run("llm", "cache", "stats", "--cache", tmp_cache, "--json")
    assert code == 0 and json.loads(out)["samples"] == 3
    target = tmp_path / "export.jsonl"
    code, _, err = _run("llm", "cache", "export", "--cache", tmp_cache, "-o", str(target))
    assert code == 0 and "exported 3 samples" in err
    lines = [json.loads(line) for line in target.read_text().splitlines()]
    assert [e["sample_index"] for e in lines] == [0, 1, 2]
    code, out, _ = _run("llm", "cache", "export", "--cache", tmp_cache)
    assert code == 0 and len(out.splitlines()) == 3
    code, out, _ = _run("llm", "cache", "clear", "--cache", tmp_cache)
    assert code == 0 and "removed 3 samples" in out
    assert "samples:    0" in _run("llm", "cache", "stats", "--cache", tmp_cache)[1]


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["llm", "complete", "x", "--llm", "llama"], 2, "unknown --llm backend"),
        (["llm", "complete", "x", "--llm", "gguf:/no/such.gguf"], 2, "not found"),
        (["llm", "info", "--llm", "embedded?n_ctx=oops"], 2, "integer"),
        (["llm", "complete", "x", "--temperature", "-1", "--cache-mode", "off"], 2, "temperature"),
        (["llm", "complete", "x", "--raw", "--system", "s"], 2, "--raw"),
        (["llm", "complete", "x", "--image", "/no/such.png"], 2, "cannot read image"),
    ],
)
def test_bad_input_exits_2_with_a_message(argv: list[str], code: int, message: str) -> None:
    """Bad specs, missing files and bad options exit 2 with an error naming the problem."""
    got, _, err = _run(*argv)
    assert got == code and message in err and "Traceback" not in err


def test_corrupt_cache_exits_3(tmp_path: Path) -> None:
    """A cache file that is not a database is reported (exit 3), never reused."""
    bad = tmp_path / "bad.sqlite3"
    bad.write_text("garbage " * 200)
    code, _, err = _run("llm", "cache", "stats", "--cache", str(bad))
    assert code == 3 and "not a valid SQLite database" in err


def test_llm_without_subcommand_prints_usage() -> None:
    """`nsplan llm` and `nsplan llm cache` alone print their usage and exit 2."""
    code, _, err = _run("llm")
    assert code == 2 and "SUBCOMMAND" in err
    code, _, err = _run("llm", "cache")
    assert code == 2 and "stats" in err


def test_shared_options_give_other_commands_a_cached_model(tmp_path: Path) -> None:
    """add_llm_arguments + model_from_args: the same options, the same cached model."""
    parser = argparse.ArgumentParser()
    add_llm_arguments(parser)
    args = parser.parse_args(["--llm", "openai:m", "--llm-base-url", "http://127.0.0.1:1/v1"])
    env = {"NSPLAN_CACHE": str(tmp_path / "c.sqlite3")}
    model = model_from_args(args, env=env)
    assert isinstance(model, CachedModel) and model.mode is CacheMode.READ_WRITE
    assert model.cache is not None and model.cache.path == tmp_path / "c.sqlite3"
    model.close()
    off = model_from_args(parser.parse_args(["--llm", "openai:m", "--cache-mode", "off"]), env=env)
    assert not isinstance(off, CachedModel)
    assert (
        cache_path(parser.parse_args([]), env={})
        == Path("~/.cache/nsplan/llm.sqlite3").expanduser()
    )
    replay = model_from_args(
        parser.parse_args(["--llm", "openai:m", "--cache-mode", "replay"]), env=env
    )
    with pytest.raises(KeyError):
        replay.complete(LLMRequest(prompt="never recorded"))


def test_context_overflow_is_bad_input_exit_2(stub: Callable[..., StubServer]) -> None:
    """A prompt too long for the model's context is the user's to fix: exit 2, named."""
    server = stub(overflow=True)
    code, _, err = _run(
        "llm", "complete", "Plan.", "--llm", "openai:stub-model", "--llm-base-url", server.url,
        "--cache-mode", "off",
    )  # fmt: skip
    assert code == 2, err
    assert "context" in err.lower() and "Traceback" not in err


def test_complete_sends_a_grammar_file(stub: Callable[..., StubServer], tmp_path: Path) -> None:
    """--grammar FILE reaches the server (grammar=llama); a missing file is bad input."""
    server = stub()
    grammar = tmp_path / "plan.gbnf"
    grammar.write_text('root ::= "(pick-up a)"')
    spec = f"openai:stub-model?base_url={server.url}&grammar=llama"
    code, out, err = _run(
        "llm", "complete", "Plan.", "--llm", spec, "--grammar", str(grammar), "--cache-mode", "off"
    )
    assert code == 0, err
    assert server.seen.generation_bodies()[0]["grammar"] == 'root ::= "(pick-up a)"'
    code, _, err = _run("llm", "complete", "x", "--grammar", str(tmp_path / "none.gbnf"))
    assert code == 2 and "cannot read the grammar file" in err
