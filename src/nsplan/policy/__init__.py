"""The offline policy: a LoRA adapter that teaches the embedded model the benchmark domains.

``data`` makes training examples from the generators (in the prompts the stages send),
``train`` fine-tunes the embedded SmolLM2 with LoRA on the CPU, ``export`` writes the adapter
as a GGUF LoRA file for llama.cpp, and ``adapter`` finds the shipped adapter and its identity.
"""

from nsplan.policy.adapter import SHIPPED_ADAPTER, AdapterInfo, load_adapter, shipped_adapter_dir
from nsplan.policy.data import (
    POLICY_PROMPT,
    TRAIN_SEED_BASE,
    TrainingExample,
    examples_for_problem,
    generate_examples,
    subproblems,
    training_items,
)
from nsplan.policy.export import export_gguf_lora
from nsplan.policy.train import TOKENS_PER_HOUR, TrainConfig, TrainResult, train

__all__ = [
    "POLICY_PROMPT",
    "SHIPPED_ADAPTER",
    "TOKENS_PER_HOUR",
    "TRAIN_SEED_BASE",
    "AdapterInfo",
    "TrainConfig",
    "TrainResult",
    "TrainingExample",
    "examples_for_problem",
    "export_gguf_lora",
    "generate_examples",
    "load_adapter",
    "shipped_adapter_dir",
    "subproblems",
    "train",
    "training_items",
]
