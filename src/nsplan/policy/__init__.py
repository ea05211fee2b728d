"""The offline policy: a LoRA adapter that teaches the embedded model the benchmark domains.

``data`` makes training examples from the generators (in the prompts the stages send),
``heldout`` names what they must leave out (the evaluation problems, by content hash),
``train`` fine-tunes the embedded SmolLM2 with LoRA on the CPU, ``export`` writes the adapter
as a GGUF LoRA file for llama.cpp, and ``adapter`` writes the adapter folder with its manifest.
Reading adapters (the shipped one, an adapter's identity) is ``nsplan.llm.adapter``'s job.
"""

from __future__ import annotations

from typing import Any

#: Public name -> defining module; imported on first use (PEP 562), so that importing one
#: part (the held-out set, the exporter) does not import the data and training code.
_WHERE = {
    "POLICY_PROMPT": "data",
    "TRAIN_SEED_BASE": "data",
    "ProblemExamples": "data",
    "Skipped": "data",
    "TrainingExample": "example_file",
    "generate_examples": "data",
    "generate_problem_examples": "data",
    "problem_examples": "data",
    "HeldOut": "heldout",
    "distinct_heldout": "heldout",
    "evaluation_heldout": "heldout",
    "shipped_training_hashes": "heldout",
    "subproblems": "data",
    "training_items": "data",
    "export_gguf_lora": "export",
    "TOKENS_PER_HOUR": "train",
    "TrainConfig": "train",
    "TrainResult": "train",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    """Import the defining module of a public name on first use (see ``_WHERE``)."""
    where = _WHERE.get(name)
    if where == "data":
        from nsplan.policy import data as module
    elif where == "example_file":
        from nsplan.policy import example_file as module  # type: ignore[no-redef]
    elif where == "heldout":
        from nsplan.policy import heldout as module  # type: ignore[no-redef]
    elif where == "export":
        from nsplan.policy import export as module  # type: ignore[no-redef]
    elif where == "train":
        from nsplan.policy import train as module  # type: ignore[no-redef]
    else:
        raise AttributeError(f"module 'nsplan.policy' has no attribute {name!r}")
    return getattr(module, name)
