"""The embedded model's thread count (issue 19 item 4): ``threads=auto`` by default, an
explicit ``threads=N`` honoured, and the count never changing greedy outputs or identity."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from nsplan.errors import LLMConfigError
from nsplan.llm import ChatMessage, LLMRequest
from nsplan.llm.embedded import (
    AUTO_MAX_THREADS,
    EmbeddedConfig,
    EmbeddedModel,
    auto_threads,
    find_embedded_model,
)
from nsplan.llm.spec import _embedded_config, parse_spec


@pytest.mark.parametrize(
    "cores,load,expected",
    [
        (1, 0.0, 1),
        (2, 0.0, 1),  # two cores: one other busy process is enough to stall two threads
        (2, 5.0, 1),
        (4, 0.0, 4),
        (4, 1.2, 2),
        (8, 0.0, AUTO_MAX_THREADS),
        (8, 6.5, 1),
        (8, 50.0, 1),
    ],
)
def test_auto_threads(cores: int, load: float, expected: int) -> None:
    """auto: one thread on <= 2 cores; else the idle cores, 1..AUTO_MAX_THREADS."""
    assert auto_threads(cores, load) == expected


def _threads(spec: str) -> int:
    return _embedded_config(parse_spec(spec), Path("m.gguf"), "gguf").n_threads


def test_threads_default_is_auto_and_reads_the_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    """No threads option (or threads=auto) resolves from the cores and the load average."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(8)))
    monkeypatch.setattr(os, "getloadavg", lambda: (1.0, 1.0, 1.0))
    assert _threads("gguf:m.gguf") == _threads("gguf:m.gguf?threads=auto") == 4
    monkeypatch.setattr(os, "getloadavg", lambda: (6.0, 6.0, 6.0))
    assert _threads("gguf:m.gguf") == 2
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert _threads("gguf:m.gguf") == 1


def test_explicit_threads_are_honoured(monkeypatch: pytest.MonkeyPatch) -> None:
    """threads=N is used as given, whatever the machine; a bad value is refused."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert _threads("gguf:m.gguf?threads=2") == 2
    assert _threads("gguf:m.gguf?threads=3") == 3
    with pytest.raises(LLMConfigError, match="threads must be an integer"):
        _threads("gguf:m.gguf?threads=many")


@pytest.mark.slow
@pytest.mark.embedded
def test_thread_count_does_not_change_greedy_output_or_identity() -> None:
    """threads=1 and threads=2 give the same greedy text for a short prompt, and the same
    identity: the count is not part of the cache key, and need not be."""
    request = LLMRequest(
        messages=(ChatMessage("user", "Name three colours."),), temperature=0.0, max_tokens=16
    )
    texts, identities = [], []
    for threads in (1, 2):
        config = EmbeddedConfig(
            find_embedded_model(), n_ctx=512, n_threads=threads, backend="embedded"
        )
        model = EmbeddedModel(config)
        try:
            texts.append(model.complete(request).samples[0].text)
            identities.append(model.identity)
        finally:
            model.close()
    assert texts[0] and texts[0] == texts[1]
    assert identities[0] == identities[1]


_POLICY_PROBE = """
import os
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model
config = EmbeddedConfig(find_embedded_model(), n_ctx=256, n_threads=1, backend="embedded")
model = EmbeddedModel(config)
model.http_address  # loads xllamacpp, and with it OpenMP
print(os.environ.get("OMP_WAIT_POLICY"))
print(dict(model.info().details)["omp_wait_policy"])
model.close()
"""


@pytest.mark.slow
@pytest.mark.embedded
@pytest.mark.parametrize("given,expected", [(None, "passive"), ("active", "active")])
def test_openmp_waits_passively_unless_the_environment_says(
    given: str | None, expected: str
) -> None:
    """Loading the model sets OMP_WAIT_POLICY=passive before OpenMP reads it (a spinning
    barrier made two threads 7-100 times slower on a busy machine); a value the user set
    stays. A fresh process each: OpenMP reads the variable once."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    out = subprocess.run(
        [sys.executable, "-c", _POLICY_PROBE],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    ).stdout.split()
    assert out == [expected, expected]
