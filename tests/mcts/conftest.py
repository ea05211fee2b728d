"""Fixtures of the MCTS tests: the real llama.cpp server (from tests/llm_server.py)."""

from llm_server import llama_server

__all__ = ["llama_server"]
