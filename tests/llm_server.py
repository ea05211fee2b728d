"""A real OpenAI-compatible HTTP server for tests: llama.cpp's, as shipped in xllamacpp.

The ``llama_server`` fixture (session scope) runs llama.cpp's HTTP server in a child process
on 127.0.0.1 with the embedded SmolLM2 GGUF (found as ``nsplan.llm.embedded`` finds it), waits
until ``/health`` answers, yields a ``LlamaServer`` and stops the process at the end of the
session. Use it from any test module::

    from llm_server import llama_server  # noqa: F401  (the fixture)

    def test_something(llama_server: LlamaServer) -> None:
        model = make_model(llama_server.spec)  # openai:smollm2?base_url=...&grammar=llama

The server runs one slot, so it refuses ``n > 1`` and the ``openai:`` backend sends one
request per sample, each with its own seed (``Fallback.N_SEPARATE_REQUESTS``): sample ``i``
is then reproducible and independent of ``n``, and no batching reorders floating-point sums.
A llama-server with several slots accepts ``n`` natively (one seed for the whole batch).

The child also exits when its stdin closes, so a test run killed with SIGKILL leaves no
server behind. Run this file directly to start a server by hand:
``python tests/llm_server.py MODEL.gguf`` prints the address and serves until stdin closes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import pytest

#: The name the server lists in /v1/models and the spec asks for.
MODEL_ALIAS = "smollm2"
#: Context size of the server's one slot (what the embedded tests use too).
N_CTX = 2048
_START_TIMEOUT_S = 120.0  # loading takes ~1 s idle; a loaded 2-core machine is much slower


@dataclass(frozen=True, slots=True)
class LlamaServer:
    """A running llama.cpp server: where it is and how nsplan reaches it.

    ``base_url`` ends in ``/v1``; ``spec`` is the ``--llm`` value that reaches it with the
    grammar sent as llama.cpp's ``grammar`` field; ``n_ctx`` is its context size.
    """

    base_url: str
    model: str
    spec: str
    n_ctx: int
    model_path: Path
    pid: int

    def spec_with(self, **options: str) -> str:
        """Return ``spec`` with more ``?key=value`` options (e.g. ``timeout="30"``)."""
        extra = "".join(f"&{k}={v}" for k, v in options.items())
        return self.spec + extra


def start_llama_server(
    model_path: Path, *, n_ctx: int = N_CTX, threads: int = 1
) -> tuple[subprocess.Popen[str], LlamaServer]:
    """Start the server process and wait until it is healthy; the caller stops it.

    One thread by default: on a shared 2-core machine llama.cpp's two threads wait on each
    other and generate 10 to 30 times slower than one.
    """
    # stderr to a file, not a pipe: nobody reads a pipe while the server runs, and a full
    # pipe would block llama.cpp's logging thread.
    log = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(
        [sys.executable, __file__, str(model_path), str(n_ctx), str(threads)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=log,
        text=True,
        start_new_session=True,  # its own process group: a Ctrl-C in pytest reaches us only
    )
    try:
        address = _read_address(proc, log)
        _wait_healthy(proc, address)
    except BaseException:
        stop_llama_server(proc)
        raise
    finally:
        log.close()
    base_url = address.rstrip("/") + "/v1"
    spec = f"openai:{MODEL_ALIAS}?base_url={base_url}&grammar=llama"
    return proc, LlamaServer(base_url, MODEL_ALIAS, spec, n_ctx, model_path, proc.pid)


def _read_address(proc: subprocess.Popen[str], log: IO[str]) -> str:
    """Return the first line the child prints (its address), or fail with its stderr."""
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.append(proc.stdout.readline()), daemon=True)  # type: ignore[union-attr]
    reader.start()
    reader.join(_START_TIMEOUT_S)
    if not lines or not lines[0].startswith("http"):
        stop_llama_server(proc)
        log.seek(0)
        err = log.read()
        raise RuntimeError(f"llama.cpp server did not start: {err[-2000:]!r}")
    return lines[0].strip()


def _wait_healthy(proc: subprocess.Popen[str], address: str) -> None:
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # loopback: no proxy
    deadline = time.monotonic() + _START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"llama.cpp server exited with {proc.returncode}")
        try:
            with opener.open(address + "/health", timeout=5) as resp:
                if json.loads(resp.read()).get("status") == "ok":
                    return
        except (OSError, ValueError, urllib.error.URLError):
            pass
        time.sleep(0.1)
    raise RuntimeError(f"llama.cpp server at {address} never became healthy")


def stop_llama_server(proc: subprocess.Popen[str]) -> None:
    """Stop the child: close its stdin (it exits by itself), then TERM, then KILL."""
    if proc.stdin is not None and not proc.stdin.closed:
        try:
            proc.stdin.close()
        except OSError:
            pass
    for sig in (None, signal.SIGTERM, signal.SIGKILL):
        if sig is not None and proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
        try:
            proc.wait(timeout=10)
            break
        except subprocess.TimeoutExpired:
            continue
    if proc.stdout is not None:
        proc.stdout.close()


@pytest.fixture(scope="session")
def llama_server() -> Iterator[LlamaServer]:
    """llama.cpp's HTTP server with the embedded SmolLM2 GGUF on 127.0.0.1 (one slot)."""
    from nsplan.llm.embedded import find_embedded_model

    proc, server = start_llama_server(find_embedded_model())
    try:
        yield server
    finally:
        stop_llama_server(proc)


def _serve(model_path: str, n_ctx: int, threads: int) -> None:
    """Run the server in this process until stdin closes (the parent is gone or done)."""
    import xllamacpp  # type: ignore[import-untyped, unused-ignore]

    params = xllamacpp.CommonParams()
    params.model.path = model_path
    params.n_ctx = n_ctx
    params.n_parallel = 1
    params.kv_unified = False
    params.cpuparams.n_threads = threads
    params.cpuparams_batch.n_threads = threads
    params.warmup = False
    params.verbosity = -1
    params.hostnames = ["127.0.0.1"]
    params.port = 0  # the kernel picks a free port; the address is printed below
    params.model_alias = {MODEL_ALIAS}  # a set: a plain string would become its letters
    server = xllamacpp.Server(params)
    print(server.listening_address, flush=True)
    sys.stdin.read()
    del server


if __name__ == "__main__":
    _serve(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else N_CTX,
           int(sys.argv[3]) if len(sys.argv) > 3 else 1)  # fmt: skip
