"""README's examples are executed, so the documentation cannot rot.

Every line starting with ``$ nsplan`` inside a ```console block of README.md is run through
``nsplan.cli.main`` from the repository root, in README order, with ``/tmp/nsplan-demo``
replaced (in the commands and in their shown output) by a fresh folder shared by all
examples. A trailing ``# exit N`` says which exit code the example is meant to have
(default 0). Lines that follow the command, up to the next
command, are its shown output: each non-empty shown line that does not end with ``...``
must appear in the real output; a line ending with ``...`` elides what varies (timings and
other variable figures), and the part before it must appear.
"""

from __future__ import annotations

import io
import re
import shlex
from pathlib import Path

import pytest

from nsplan.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _examples() -> list[tuple[str, int, list[str]]]:
    examples: list[tuple[str, int, list[str]]] = []
    in_console = False
    for line in README.read_text().splitlines():
        if line.startswith("```"):
            in_console = line.strip() == "```console"
            continue
        if not in_console:
            continue
        if line.startswith("$ nsplan "):
            command = line[2:]
            m = re.search(r"\s+# exit (\d+)\s*$", command)
            code = int(m.group(1)) if m else 0
            command = command[: m.start()] if m else command
            examples.append((command, code, []))
        elif line.startswith("$ "):
            examples.append(("", 0, []))  # a non-nsplan shell line: not executed
        elif examples and examples[-1][0]:
            examples[-1][2].append(line)
    return [e for e in examples if e[0]]


EXAMPLES = _examples()


def test_readme_has_examples() -> None:
    """README shows at least one runnable example per command group."""
    groups = {shlex.split(cmd)[1] for cmd, _, _ in EXAMPLES}
    assert {"validate", "solve", "generate"} <= groups


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One folder shared by the examples, which build on each other in README order."""
    return tmp_path_factory.mktemp("nsplan-demo")


@pytest.mark.slow
@pytest.mark.parametrize(("command", "code", "shown"), EXAMPLES, ids=[e[0][:60] for e in EXAMPLES])
def test_readme_example_runs(
    command: str, code: int, shown: list[str], demo_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The example exits with its stated code and prints what README shows."""
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("NSPLAN_CACHE", str(demo_dir / "cache.sqlite3"))
    argv = [arg.replace("/tmp/nsplan-demo", str(demo_dir)) for arg in shlex.split(command)[1:]]
    out, err = io.StringIO(), io.StringIO()
    got = main(argv, out=out, err=err)
    text = out.getvalue() + err.getvalue()
    assert got == code, f"{command!r} exited {got}:\n{text}"
    for line in shown:
        # A line ending in "..." elides what varies (timings): the part before it must appear.
        shown_line = line.strip().removesuffix("...").strip()
        if shown_line:
            shown_line = shown_line.replace("/tmp/nsplan-demo", str(demo_dir))
            assert shown_line in text, f"README shows {line!r}; got:\n{text}"
