"""docs/up.md's Python example runs and prints what its comments say, so it cannot rot."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "up.md"


def test_docs_example_runs_as_shown() -> None:
    """The one ```python block executes; each ``print(...)  # shown`` prints ``shown``."""
    (code,) = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    shown = [line.split("# ", 1)[1] for line in code.splitlines() if "print(" in line]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(DOC), "exec"), {})  # noqa: S102 - the documentation's own code
    text = re.sub(r"\x1b\[[0-9;]*m", "", out.getvalue())  # UP colours its credits
    credits = ("NOTE:", "  *")  # UP prints credits where the example prints
    printed = [line for line in text.splitlines() if line.strip() and not line.startswith(credits)]
    assert printed == shown
