"""A small OpenAI-compatible HTTP server for tests, bound to 127.0.0.1 on a free port.

It speaks /v1/chat/completions, /v1/completions and /v1/models, and can be told to misbehave
the ways real servers do: refuse or ignore n > 1, send no log-probabilities, refuse them,
answer 429/5xx a few times, send malformed JSON, reject the key or the model, stall.
"""

from __future__ import annotations

import json
import random
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

WORDS = ["(pick-up a)", "(stack a b)", "(unstack c a)", "(put-down c)", "done", "é"]


@dataclass
class Behaviour:
    """How the stub answers; every field defaults to a well-behaved server."""

    refuse_n: bool = False  # 400 naming param "n" when n > 1
    refuse_n_message: str = "only n=1 is supported"
    refuse_n_param: str | None = "n"
    ignore_n: bool = False  # answer n > 1 with a single choice
    omit_logprobs: bool = False  # never send logprobs
    refuse_logprobs: bool = False  # 400 when logprobs are asked for
    fail_first: int = 0  # answer fail_status to the first k generation requests
    fail_status: int = 429
    retry_after: str | None = None
    malformed: bool = False  # 200 with a body that is not JSON
    no_choices: bool = False  # 200 with JSON lacking "choices"
    status: int | None = None  # answer every request with this status (401, 404, ...)
    delay_s: float = 0.0  # stall before answering generation requests
    overflow: bool = False  # 400 "maximum context length" error
    list_models: bool = True
    context_length: int = 2048
    reply: str | None = None  # answer every sample with exactly this text (a scripted model)


@dataclass
class Seen:
    """What the stub received (for assertions)."""

    requests: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def generation_bodies(self) -> list[dict[str, Any]]:
        with self.lock:
            return [b for p, b in self.requests if p.endswith("completions")]


def _generate(
    prompt: str, seed: object, index: int, max_tokens: int
) -> tuple[list[str], list[float], str]:
    rng = random.Random(f"{prompt}|{seed}|{index}")
    pieces: list[str] = []
    for i in range(rng.randint(2, 5)):
        word = rng.choice(WORDS)
        pieces.append(word if i == 0 else "\n" + word)
    finish = "stop"
    if len(pieces) > max_tokens:
        pieces, finish = pieces[:max_tokens], "length"
    logprobs = [-round(rng.random() * 3, 6) for _ in pieces]
    return pieces, logprobs, finish


class _QuietServer(ThreadingHTTPServer):
    def handle_error(self, request: Any, client_address: Any) -> None:
        # A client that timed out hangs up before the (deliberately slow) answer: expected.
        pass


class StubServer:
    """Run the stub in a background thread; use as a context manager."""

    def __init__(self, behaviour: Behaviour | None = None) -> None:
        self.behaviour = behaviour or Behaviour()
        self.seen = Seen()
        self._failures_left = self.behaviour.fail_first
        self._lock = threading.Lock()
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, format: str, *args: Any) -> None:  # quiet
                pass

            def _send(
                self, status: int, payload: object, headers: dict[str, str] | None = None
            ) -> None:
                body = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                for k, v in (headers or {}).items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self) -> None:
                with stub.seen.lock:
                    stub.seen.requests.append((self.path, {}))
                b = stub.behaviour
                if b.status is not None:
                    self._send(b.status, {"error": {"message": f"status {b.status}"}})
                elif self.path.rstrip("/") == "/v1/models" and b.list_models:
                    self._send(
                        200,
                        {
                            "object": "list",
                            "data": [
                                {
                                    "id": "stub-model",
                                    "object": "model",
                                    "context_length": b.context_length,
                                }
                            ],
                        },
                    )
                else:
                    self._send(404, {"error": {"message": "no such endpoint"}})

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length") or 0)
                body = json.loads(self.rfile.read(length) or b"{}")
                with stub.seen.lock:
                    stub.seen.requests.append((self.path, body))
                status, payload, headers = stub.answer(self.path, body)
                self._send(status, payload, headers)

        self._server = _QuietServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self._server.block_on_close = False
        self._thread = threading.Thread(
            target=self._server.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True
        )

    @property
    def url(self) -> str:
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}/v1"

    def __enter__(self) -> StubServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def answer(self, path: str, body: dict[str, Any]) -> tuple[int, object, dict[str, str]]:
        b = self.behaviour
        if b.status is not None:
            return b.status, {"error": {"message": f"status {b.status}", "type": "error"}}, {}
        chat = path.rstrip("/").endswith("/chat/completions")
        if not chat and not path.rstrip("/").endswith("/completions"):
            return 404, {"error": {"message": "no such endpoint"}}, {}
        with self._lock:
            if self._failures_left > 0:
                self._failures_left -= 1
                headers = {"Retry-After": b.retry_after} if b.retry_after else {}
                return b.fail_status, {"error": {"message": "busy, try later"}}, headers
        if b.delay_s:
            time.sleep(b.delay_s)
        if body.get("model") != "stub-model":
            return 404, {"error": {"message": f"model {body.get('model')} does not exist"}}, {}
        n = int(body.get("n") or 1)
        wants_logprobs = bool(body.get("logprobs"))
        if b.overflow:
            return (
                400,
                {"error": {"message": "This model's maximum context length is 2048 tokens"}},
                {},
            )
        if b.refuse_n and n > 1:
            return 400, {"error": {"message": b.refuse_n_message, "param": b.refuse_n_param}}, {}
        if b.refuse_logprobs and wants_logprobs:
            return 400, {"error": {"message": "logprobs are not supported", "param": None}}, {}
        if b.malformed:
            return 200, b"{'choices': oops", {}
        if b.no_choices:
            return 200, {"id": "x", "object": "chat.completion"}, {}
        if b.ignore_n:
            n = 1
        prompt = json.dumps(body.get("messages")) if chat else str(body.get("prompt"))
        choices = []
        completion_tokens = 0
        for i in range(n):
            if b.reply is not None:
                pieces = [w if k == 0 else " " + w for k, w in enumerate(b.reply.split(" "))]
                logprobs, finish = [-0.5] * len(pieces), "stop"
            else:
                pieces, logprobs, finish = _generate(
                    prompt, body.get("seed"), i, int(body.get("max_tokens") or 16)
                )
            text = "".join(pieces)
            completion_tokens += len(pieces)
            choice: dict[str, Any] = {"index": i, "finish_reason": finish}
            lp: object = None
            if wants_logprobs and not b.omit_logprobs:
                if chat:
                    lp = {
                        "content": [
                            {
                                "token": p,
                                "logprob": v,
                                "bytes": list(p.encode()),
                                "top_logprobs": [],
                            }
                            for p, v in zip(pieces, logprobs, strict=True)
                        ]
                    }
                else:
                    offsets = [sum(len(p) for p in pieces[:k]) for k in range(len(pieces))]
                    lp = {
                        "tokens": pieces,
                        "token_logprobs": logprobs,
                        "text_offset": offsets,
                        "top_logprobs": None,
                    }
            if chat:
                choice["message"] = {"role": "assistant", "content": text}
            else:
                choice["text"] = text
            choice["logprobs"] = lp
            choices.append(choice)
        reply = {
            "id": "stub",
            "object": "chat.completion" if chat else "text_completion",
            "model": body.get("model"),
            "choices": choices,
            "usage": {
                "prompt_tokens": 7,
                "completion_tokens": completion_tokens,
                "total_tokens": 7 + completion_tokens,
            },
        }
        return 200, reply, {}


def free_port() -> int:
    """Return a port on 127.0.0.1 that nothing listens on (bound, then released)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cache_writer(path: str, worker: int, count: int, shared: int, barrier_path: str) -> int:
    """Write ``count`` own samples and ``shared`` common ones to the cache at ``path``.

    Run in a spawned process by the concurrency test; waits for a start file so that both
    processes write at the same time.
    """
    from pathlib import Path

    from nsplan.llm import (
        FinishReason,
        LLMCache,
        LLMRequest,
        ModelIdentity,
        Sample,
        Token,
        Usage,
        request_key,
    )

    deadline = time.monotonic() + 30
    while not Path(barrier_path).exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    identity = ModelIdentity("stub", "concurrency")
    written = 0
    with LLMCache(path) as cache:
        for i in range(count + shared):
            prompt = f"shared {i}" if i < shared else f"worker {worker} item {i}"
            request = LLMRequest(prompt=prompt)
            text = f"answer to {prompt}"
            sample = Sample(0, text, (Token(text, -0.5, 0),), FinishReason.STOP, Usage(3, 1, 0.001))
            written += cache.put(request_key(identity, request), identity, request, [sample])
    return written


class CountingModel:
    """A fake LanguageModel: deterministic samples per (request, index), counts its calls.

    ``fail_with`` makes every call raise it, to check that a failed call stores nothing.
    """

    def __init__(self, name: str = "counting", fail_with: Exception | None = None) -> None:
        from nsplan.llm import ModelIdentity

        self.calls: list[Any] = []
        self.info_calls = 0
        self.closed = 0
        self.fail_with = fail_with
        self._identity = ModelIdentity("fake", name, (("version", "1"),))

    @property
    def identity(self) -> Any:
        return self._identity

    def complete(self, request: Any) -> Any:
        from nsplan.llm import Completion, FinishReason, Sample, Token, Usage

        self.calls.append(request)
        if self.fail_with is not None:
            raise self.fail_with
        samples = []
        for i in request.sample_indices:
            text = f"{request.prompt or request.messages[-1].content} #{i} t={request.temperature}"
            tokens = (Token(text[:3], -0.25, 0), Token(text[3:], -0.5, 3))
            samples.append(Sample(i, text, tokens, FinishReason.STOP, Usage(4, 2, 0.01)))
        usage = Usage(4, 2 * len(samples), 0.01 * len(samples))
        return Completion(tuple(samples), usage, self._identity.model)

    def info(self) -> Any:
        from nsplan.llm import ModelInfo

        self.info_calls += 1
        return ModelInfo("fake", self._identity.model, 100, True, True)

    def close(self) -> None:
        self.closed += 1
