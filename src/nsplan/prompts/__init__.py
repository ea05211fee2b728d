"""Prompt files and shipped in-context examples: versioned package data, read in one place.

A sectioned prompt file (``<name>.txt``) starts with ``version: <name>-<n>`` and holds
sections ``=== section ===`` whose text uses ``$placeholders`` (``string.Template``); the
version goes into every record, and the text into every cache key, so changing a prompt
never replays an old answer. The decomposition and plan-sampling prompts are single
templates without sections (``prompt_text``). Shipped examples live under
``examples/<benchmark domain>/`` (``example_text``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from string import Template

from nsplan.errors import ConfigError

__all__ = ["PromptTemplate", "example_text", "load_prompt", "prompt_text", "without_comments"]

_SECTION = re.compile(r"^=== ([a-z0-9-]+) ===$", re.MULTILINE)


@dataclass(frozen=True, slots=True)
class PromptTemplate:
    """One sectioned prompt file: its version and its named sections."""

    name: str
    version: str
    sections: tuple[tuple[str, str], ...]

    def section(self, key: str) -> str:
        """Return one section's raw text; raises ConfigError if the file lacks it."""
        for name, text in self.sections:
            if name == key:
                return text
        raise ConfigError(f"prompt {self.name!r} has no section {key!r}")

    def fill(self, key: str, **values: str) -> str:
        """Fill one section's ``$placeholders``; a missing value is a ConfigError."""
        try:
            return Template(self.section(key)).substitute(values).strip("\n")
        except (KeyError, ValueError) as exc:
            raise ConfigError(f"prompt {self.name!r} section {key!r}: {exc}") from exc


def prompt_text(name: str) -> str:
    """Return the text of ``<name>.txt``; raises ConfigError when there is no such prompt."""
    try:
        return resources.files("nsplan.prompts").joinpath(f"{name}.txt").read_text("utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise ConfigError(f"no prompt file {name!r}") from exc


def load_prompt(name: str) -> PromptTemplate:
    """Read the sectioned prompt ``<name>.txt``; raises ConfigError when malformed."""
    text = prompt_text(name)
    first, _, rest = text.partition("\n")
    if not first.startswith("version: "):
        raise ConfigError(f"prompt {name!r} must start with a 'version: ...' line")
    parts = _SECTION.split(rest)
    sections = tuple((parts[i], parts[i + 1]) for i in range(1, len(parts) - 1, 2))
    return PromptTemplate(name, first.removeprefix("version: ").strip(), sections)


def example_text(domain_name: str, file_name: str) -> str | None:
    """Return a shipped example file of a benchmark domain (registry name), or None."""
    ref = resources.files("nsplan.prompts").joinpath(f"examples/{domain_name}/{file_name}")
    try:
        return ref.read_text("utf-8")
    except (FileNotFoundError, OSError):
        return None


def without_comments(pddl: str) -> str:
    """Return PDDL text without its comments and blank lines, as every prompt shows a domain.

    Comments cost tokens and may say things the model should not rely on; the text is
    otherwise unchanged, so the model sees the domain as written.
    """
    lines = (re.sub(r";.*", "", line).rstrip() for line in pddl.splitlines())
    return "\n".join(line for line in lines if line.strip())
