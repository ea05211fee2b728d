"""``nsplan llm``: describe a model, sample from it, and manage the model-call cache.

Other commands that use a model call ``add_llm_arguments(parser)`` and ``model_from_args(args)``
so that every command takes the same ``--llm``, ``--llm-base-url``, ``--cache`` and
``--cache-mode`` options and gets the same cached model.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TextIO

from nsplan.cli.argtypes import bounded_int
from nsplan.cli.exit_codes import ExitCode
from nsplan.errors import ConfigError
from nsplan.llm import (
    DEFAULT_SPEC,
    ENV_LLM,
    CachedModel,
    CacheMode,
    ChatMessage,
    Completion,
    Image,
    LanguageModel,
    LLMCache,
    LLMRequest,
    ModelInfo,
    make_model,
)
from nsplan.llm.cache_file import user_cache_root

__all__ = ["ENV_CACHE", "add_llm_arguments", "cache_path", "model_from_args", "register"]

ENV_CACHE = "NSPLAN_CACHE"
#: Bounds of ``llm complete``: every sample and token is held in memory (and in the cache),
#: so 10^8 samples ran for minutes and took 23 GB before failing.
MAX_SAMPLES = 1000
MAX_TOKENS = 65536
_DEFAULT_CACHE = "$XDG_CACHE_HOME/nsplan/llm.sqlite3, else ~/.cache/nsplan/llm.sqlite3"


def add_llm_arguments(parser: argparse.ArgumentParser, *, cache: bool = True) -> None:
    """Add the model options shared by every command that calls a model."""
    group = parser.add_argument_group("language model")
    group.add_argument(
        "--llm",
        metavar="SPEC",
        default=None,
        help=f"embedded | gguf:PATH | openai:MODEL | hf:DIR, with ?key=value options "
        f"(default: ${ENV_LLM}, else {DEFAULT_SPEC})",
    )
    group.add_argument(
        "--llm-base-url",
        metavar="URL",
        default=None,
        help="base URL of an OpenAI-compatible server (default: $OPENAI_BASE_URL, else OpenAI)",
    )
    if cache:
        add_cache_path_argument(group)
        group.add_argument(
            "--cache-mode",
            choices=[m.value for m in CacheMode],
            default=CacheMode.READ_WRITE.value,
            help="rw: record and replay (default); replay: a miss is an error; off: no cache",
        )


def add_cache_path_argument(parser: argparse.ArgumentParser | Any) -> None:
    """Add ``--cache PATH``."""
    parser.add_argument(
        "--cache",
        metavar="PATH",
        default=None,
        help=f"model-call cache file (default: ${ENV_CACHE}, else {_DEFAULT_CACHE})",
    )


def cache_path(args: argparse.Namespace, env: Mapping[str, str] | None = None) -> Path:
    """Return the cache file named by ``--cache``, ``$NSPLAN_CACHE`` or the default.

    The default follows the XDG base-directory rules: ``$XDG_CACHE_HOME/nsplan/llm.sqlite3``
    when that variable holds an absolute path (the specification says to ignore a relative
    one), else ``~/.cache/nsplan/llm.sqlite3``.
    """
    source = os.environ if env is None else env
    chosen = getattr(args, "cache", None) or source.get(ENV_CACHE)
    if chosen:
        return Path(chosen).expanduser()
    return user_cache_root(source) / "llm.sqlite3"


def model_from_args(
    args: argparse.Namespace, env: Mapping[str, str] | None = None
) -> LanguageModel:
    """Build the model the options name, wrapped in the cache unless ``--cache-mode off``.

    The caller owns the result and should ``close()`` it.
    """
    mode = CacheMode.parse(getattr(args, "cache_mode", CacheMode.OFF.value))
    path = cache_path(args, env)
    if mode is not CacheMode.OFF and getattr(args, "cache", None) and not path.parent.is_dir():
        # A mistyped --cache folder is refused before the model loads; the default is made.
        raise ConfigError(f"--cache {path}: the folder {path.parent} does not exist")
    model = make_model(args.llm, base_url=args.llm_base_url, env=env)
    if mode is CacheMode.OFF:
        return model
    # Replay only reads: open read-only, so a cache in a read-only folder replays, and a
    # mistyped path is reported instead of becoming an empty database.
    try:
        cache = LLMCache(path, readonly=mode is CacheMode.REPLAY)
    except BaseException:
        model.close()
        raise
    return CachedModel(model, cache, mode)


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``nsplan llm`` and its subcommands."""
    llm = subparsers.add_parser(
        "llm",
        help="language models: info, complete, cache",
        description="Describe a language model, sample from it, manage the call cache.",
    )
    llm.set_defaults(run=_usage(llm))
    sub = llm.add_subparsers(dest="llm_command", metavar="SUBCOMMAND")

    info = sub.add_parser("info", help="describe a model: context size, logprobs, n > 1")
    add_llm_arguments(info, cache=False)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(run=_run_info)

    complete = sub.add_parser(
        "complete",
        help="sample from a model and print per-token log-probabilities",
        description="Send PROMPT as a user message (or raw with --raw) and print the samples.",
    )
    complete.add_argument("prompt", metavar="PROMPT", help="the prompt text")
    add_llm_arguments(complete)
    sampling = complete.add_argument_group("sampling")
    sampling.add_argument(
        "-n",
        type=bounded_int(1, MAX_SAMPLES),
        default=1,
        metavar="N",
        help=f"samples, 1..{MAX_SAMPLES} (default 1)",
    )
    sampling.add_argument("--temperature", type=float, default=1.0, metavar="T", help="default 1.0")
    sampling.add_argument("--top-p", type=float, default=1.0, metavar="P", help="default 1.0")
    sampling.add_argument(
        "--max-tokens",
        type=bounded_int(1, MAX_TOKENS),
        default=128,
        metavar="N",
        help=f"1..{MAX_TOKENS} (default 128)",
    )
    sampling.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="default 0 (sample i uses a seed from S, i)",
    )
    sampling.add_argument(
        "--stop", action="append", default=[], metavar="TEXT", help="stop string (repeatable)"
    )
    sampling.add_argument(
        "--grammar",
        metavar="FILE",
        help="a GBNF grammar file the samples must follow (embedded, gguf:, and openai: with "
        "?grammar=llama|vllm; other backends drop it and report no_grammar)",
    )
    complete.add_argument("--raw", action="store_true", help="send PROMPT as a raw completion")
    complete.add_argument("--system", metavar="TEXT", help="a system message before PROMPT")
    complete.add_argument(
        "--image", action="append", default=[], metavar="PATH", help="attach an image"
    )
    complete.add_argument("--no-tokens", action="store_true", help="omit the token table")
    complete.add_argument("--json", action="store_true", help="print JSON")
    complete.set_defaults(run=_run_complete)

    cache = sub.add_parser("cache", help="inspect, export or clear the model-call cache")
    cache.set_defaults(run=_usage(cache))
    cache_sub = cache.add_subparsers(dest="cache_command", metavar="ACTION")
    stats = cache_sub.add_parser("stats", help="count entries and check the file")
    add_cache_path_argument(stats)
    stats.add_argument("--json", action="store_true", help="print JSON")
    stats.set_defaults(run=_run_cache_stats)
    export = cache_sub.add_parser("export", help="write every entry as JSON lines")
    add_cache_path_argument(export)
    export.add_argument("--output", "-o", metavar="FILE", help="write here instead of stdout")
    export.set_defaults(run=_run_cache_export)
    clear = cache_sub.add_parser("clear", help="delete every entry")
    add_cache_path_argument(clear)
    clear.set_defaults(run=_run_cache_clear)


_Run = Callable[[argparse.Namespace, TextIO, TextIO], int]


def _usage(parser: argparse.ArgumentParser) -> _Run:
    """Return a run function that prints ``parser``'s help (a group named without action)."""

    def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
        parser.print_help(err)
        return ExitCode.BAD_INPUT

    return run


# -- info -----------------------------------------------------------------------------------


def _run_info(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    model = make_model(args.llm, base_url=args.llm_base_url)
    try:
        info = model.info()
    finally:
        model.close()
    if args.json:
        print(json.dumps(info.to_record(), indent=2), file=out)
    else:
        _print_info(info, out)
    return ExitCode.OK


def _yes_no(value: bool | None) -> str:
    return "unknown" if value is None else ("yes" if value else "no")


def _print_info(info: ModelInfo, out: TextIO) -> None:
    rows = [
        ("backend", info.backend),
        ("model", info.model),
        ("context size", str(info.context_size) if info.context_size else "unknown"),
        ("log-probabilities", _yes_no(info.supports_logprobs)),
        ("n > 1", _yes_no(info.supports_n)),
        ("multimodal", _yes_no(info.multimodal)),
        *info.details,
    ]
    width = max(len(k) for k, _ in rows) + 1
    for key, value in rows:
        print(f"{key + ':':<{width}} {value}", file=out)


# -- complete -------------------------------------------------------------------------------


def _request(args: argparse.Namespace) -> LLMRequest:
    common: dict[str, Any] = {
        "n": args.n,
        "temperature": args.temperature,
        "top_p": args.top_p,
        "seed": args.seed,
        "max_tokens": args.max_tokens,
        "stop": tuple(args.stop),
        "grammar": _read_grammar(args.grammar),
    }
    if args.raw:
        if args.system or args.image:
            raise ConfigError("--raw sends a plain prompt: it takes no --system or --image")
        return LLMRequest(prompt=args.prompt, **common)
    messages = []
    if args.system:
        messages.append(ChatMessage("system", args.system))
    images = tuple(Image.from_path(p) for p in args.image)
    messages.append(ChatMessage("user", args.prompt, images))
    return LLMRequest(messages=tuple(messages), **common)


def _read_grammar(path: str | None) -> str | None:
    if path is None:
        return None
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read the grammar file {path}: {exc}") from exc


def _run_complete(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    request = _request(args)
    model = model_from_args(args)
    try:
        completion = model.complete(request)
    finally:
        model.close()
    if args.json:
        print(json.dumps(completion.to_record(), indent=2, ensure_ascii=False), file=out)
    else:
        _print_completion(completion, out, tokens=not args.no_tokens)
    return ExitCode.OK


def _print_completion(completion: Completion, out: TextIO, *, tokens: bool) -> None:
    for sample in completion.samples:
        where = ", from cache" if sample.cached else ""
        weight = f"logprob {sample.logprob:.4f}" if sample.has_logprobs else "no logprobs"
        print(
            f"=== sample {sample.index} (finish: {sample.finish_reason.value}, "
            f"{len(sample.tokens)} tokens, {weight}{where}) ===",
            file=out,
        )
        print(sample.text, file=out)
        if tokens and sample.tokens:
            print("--- tokens: offset, logprob, text ---", file=out)
            for token in sample.tokens:
                print(f"{token.offset:6d} {token.logprob:10.4f}  {token.text!r}", file=out)
    usage = completion.usage
    print(
        f"usage: {usage.prompt_tokens} prompt + {usage.completion_tokens} completion tokens, "
        f"{usage.wall_time_s:.3f} s; {completion.cached_samples}/{len(completion.samples)} "
        "samples from cache",
        file=out,
    )
    if completion.fallbacks:
        print(f"fallbacks: {', '.join(f.value for f in completion.fallbacks)}", file=out)


# -- cache ----------------------------------------------------------------------------------


def _run_cache_stats(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    with LLMCache(cache_path(args), readonly=True) as cache:
        stats = cache.stats()
    if args.json:
        print(json.dumps(stats.to_record(), indent=2), file=out)
        return _integrity_code(stats.integrity, err)
    print(f"cache:      {stats.path}", file=out)
    print(f"samples:    {stats.samples}", file=out)
    print(f"requests:   {stats.requests}", file=out)
    print(f"size:       {stats.size_bytes} bytes", file=out)
    print(f"journal:    {stats.journal_mode}", file=out)
    print(f"integrity:  {stats.integrity}", file=out)
    for backend, model, n in stats.models:
        print(f"  {backend} {model}: {n} samples", file=out)
    return _integrity_code(stats.integrity, err)


def _integrity_code(integrity: str, err: TextIO) -> int:
    """Return 0 for a sound file, else say so and return 3 (replay and export refuse it)."""
    if integrity == "ok":
        return ExitCode.OK
    print(f"nsplan: error: the cache is damaged: {integrity}", file=err)
    return ExitCode.FAILURE


def _run_cache_export(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    with LLMCache(cache_path(args), readonly=True) as cache:
        if args.output:
            target = Path(args.output)
            try:
                with target.open("w", encoding="utf-8") as fh:
                    count = _write_entries(cache, fh)
            except OSError as exc:
                raise ConfigError(f"cannot write {target}: {exc.strerror or exc}") from exc
            print(f"exported {count} samples to {target}", file=err)
        else:
            _write_entries(cache, out)
    return ExitCode.OK


def _write_entries(cache: LLMCache, stream: TextIO) -> int:
    count = 0
    for entry in cache.entries():
        stream.write(json.dumps(entry, ensure_ascii=False, sort_keys=True) + "\n")
        count += 1
    return count


def _run_cache_clear(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    with LLMCache(cache_path(args), create=False) as cache:
        removed = cache.clear()
    print(f"removed {removed} samples from {cache.path}", file=out)
    return ExitCode.OK
