"""Streamed generation in llama.cpp: progress while a call runs, and stopping at a deadline.

A request with a deadline or a progress callback is streamed: llama.cpp hands over each token
(and, with ``return_progress``, each batch of prompt it has read) to a callback, which reports
progress and, once the deadline passes, returns True; xllamacpp then drops the stream and
llama.cpp cancels the generation, so the slot is free at once. The prompt is read in batches
of ``PROMPT_BATCH`` tokens, so a long prompt can be stopped between batches too (measured on
one thread of a busy 2-core machine: 1 to 2.5 s per batch of SmolLM2, and a 1462-token prompt
read no slower than in one batch of 2048). A streamed reply carries no log-probability for
the end-of-turn token and may split tokens differently at a stop string; text and finish
reason are the same as unstreamed.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import Any

from nsplan.errors import LLMResponseError
from nsplan.llm.types import LLMRequest, Progress

__all__ = ["PROMPT_BATCH", "Tally", "stream_reply"]

# Prompt tokens read per llama.cpp batch: a deadline can stop a long prompt only between
# batches (see the module docstring).
PROMPT_BATCH = 128


class Tally:
    """Counts one call's generated tokens over its samples (threads share it) for Progress."""

    def __init__(self, request: LLMRequest) -> None:
        self._request = request
        self._lock = threading.Lock()
        self._tokens = 0
        self._done = 0

    def report(self, new_tokens: int, prompt_done: int = 0, prompt_total: int = 0) -> None:
        """Count ``new_tokens`` more and tell the request's progress callback, if any."""
        callback = self._request.progress
        with self._lock:
            self._tokens += new_tokens
            event = Progress(
                self._request.stage,
                self._tokens,
                self._done,
                self._request.n,
                prompt_done,
                prompt_total,
            )
        if callback is not None:
            callback(event)

    def finished(self) -> None:
        """Count one more finished sample."""
        with self._lock:
            self._done += 1


def stream_reply(
    handle: Callable[..., Any], body: dict[str, Any], request: LLMRequest, tally: Tally
) -> tuple[dict[str, Any], bool]:
    """Run one streamed generation; return the reply rebuilt unstreamed, and if time ran out.

    The callback runs inside llama.cpp's loop, where xllamacpp turns anything it raises into
    "stop"; so what the progress callback raises (Ctrl-C's KeyboardInterrupt too) is kept and
    raised again here, after llama.cpp has let go of the generation.
    """
    chat = request.is_chat
    text: list[str] = []
    tokens: list[Any] = []
    finish: list[object] = [None]
    usage: dict[str, Any] = {}
    error: dict[str, Any] = {}
    raised: list[BaseException] = []
    timed_out = [False]
    prompt_total = [0]
    deadline = request.deadline

    def on_chunk(chunk: Any) -> bool:
        try:
            if not isinstance(chunk, Mapping):
                error["error"] = {"message": f"unreadable stream chunk: {chunk!r:.200}"}
                return True
            if "error" in chunk:
                error["error"] = chunk["error"]
                return True
            if isinstance(chunk.get("usage"), Mapping):
                usage.update(chunk["usage"])
            new = 0
            for choice in chunk.get("choices") or ():
                part = (choice.get("delta") or {}).get("content") if chat else choice.get("text")
                if isinstance(part, str):
                    text.append(part)
                entries = (choice.get("logprobs") or {}).get("content")
                if isinstance(entries, list):
                    tokens.extend(entries)
                    new += len(entries)
                if choice.get("finish_reason") is not None:
                    finish[0] = choice["finish_reason"]
            read = chunk.get("prompt_progress")
            if isinstance(read, Mapping):
                done = int(read.get("processed", 0)) + int(read.get("cache", 0))
                prompt_total[0] = int(read.get("total", 0))
                tally.report(new, done, prompt_total[0])
            elif new:
                tally.report(new)
            if deadline is not None and deadline.passed():
                timed_out[0] = True
                return True
            return False
        except BaseException as exc:  # noqa: BLE001 - re-raised below, outside llama.cpp
            raised.append(exc)
            return True

    handle(body | {"stream": True, "return_progress": True}, on_chunk)
    if raised:
        raise raised[0]
    if error:
        return error, False
    if finish[0] is None and not timed_out[0]:
        raise LLMResponseError("llama.cpp ended the stream without a finish reason")
    content = "".join(text)
    choice: dict[str, Any] = {"index": 0, "logprobs": {"content": tokens}}
    choice["finish_reason"] = finish[0] if finish[0] is not None else "length"
    if chat:
        choice["message"] = {"role": "assistant", "content": content}
    else:
        choice["text"] = content
    if not usage:  # stopped before llama.cpp's last chunk, which carries the usage
        usage = {"prompt_tokens": prompt_total[0], "completion_tokens": len(tokens)}
    return {"choices": [choice], "usage": usage}, timed_out[0]
