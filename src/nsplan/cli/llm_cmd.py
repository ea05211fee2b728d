"""Placeholder: this command group is being written; it registers no command yet."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register no command (placeholder until the group is written)."""
