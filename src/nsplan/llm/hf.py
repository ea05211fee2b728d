"""A local Hugging Face ``transformers`` causal LM, on CPU or GPU (the optional ``hf`` extra).

Token log-probabilities are read from the model's own logits (a log-softmax at temperature 1,
the same quantity llama.cpp and OpenAI report), so weights are comparable across backends.
The decoding loop (``hf_decode``) runs on NumPy arrays and takes the model as a step function,
which keeps the sampling logic testable without torch; torch and transformers are imported on
first use.
"""

from __future__ import annotations

import hashlib
import inspect
import re
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nsplan.errors import ConfigError, ContextOverflowError, LLMConfigError
from nsplan.llm._reply import ParsedChoice, build_sample
from nsplan.llm.hf_decode import decode, detokenizer
from nsplan.llm.types import (
    Completion,
    Fallback,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    Progress,
    Sample,
    Usage,
    merge_fallbacks,
    sample_seed,
)

__all__ = ["HFConfig", "HFModel", "decode"]

_WEIGHT_SUFFIXES = (".safetensors", ".bin", ".pt")
_DEVICES = ("auto", "cpu", "cuda", "mps")
_DTYPES = ("auto", "float32", "float16", "bfloat16")
# Besides config.json: the files that decide tokens, chat formatting and end-of-sequence.
_SHAPING_FILES = (
    "generation_config.json",
    "tokenizer.json",
    "tokenizer_config.json",
    "special_tokens_map.json",
    "added_tokens.json",
    "chat_template.jinja",
    "chat_template.json",
    "tokenizer.model",
    "vocab.json",
    "merges.txt",
)


@dataclass(frozen=True, slots=True)
class HFConfig:
    """Where the model folder is and where to run it.

    ``dtype="auto"`` computes in float32 whatever dtype the checkpoint was saved in, so that
    log-probabilities do not depend on how a model happened to be uploaded.
    """

    path: Path
    device: str = "auto"
    dtype: str = "auto"

    def __post_init__(self) -> None:
        if self.device not in _DEVICES and not self.device.startswith("cuda:"):
            raise ConfigError(f"device must be one of {', '.join(_DEVICES)} or cuda:N")
        if self.dtype not in _DTYPES:
            raise ConfigError(f"dtype must be one of {', '.join(_DTYPES)}")


def _fingerprint(path: Path) -> tuple[tuple[str, str], ...]:
    """Hash the config, tokenizer and generation files, and the weight files' names and sizes.

    The tokenizer, the chat template and the end-of-sequence ids shape the samples as much as
    the weights do, so a folder with a different one must not answer from another's cache.
    Weights are named by size only: hashing gigabytes on every start would be too slow.
    """
    config = path / "config.json"
    if not config.is_file():
        raise LLMConfigError(f"{path} has no config.json: pass a Hugging Face model folder")
    weights = sorted(
        (p.name, p.stat().st_size) for p in path.iterdir() if p.suffix in _WEIGHT_SUFFIXES
    )
    if not weights:
        raise LLMConfigError(f"{path} holds no weight files (*.safetensors, *.bin)")
    digest = hashlib.sha256(config.read_bytes())
    for name in _SHAPING_FILES:
        if (path / name).is_file():
            digest.update(f"{name}:".encode())
            digest.update(hashlib.sha256((path / name).read_bytes()).digest())
    for name, size in weights:
        digest.update(f"{name}:{size};".encode())
    return (("config_and_weights", digest.hexdigest()),)


class HFModel:
    """A transformers causal LM loaded on first use."""

    def __init__(self, config: HFConfig, *, clock: Callable[[], float] = time.perf_counter) -> None:
        if not config.path.is_dir():
            raise LLMConfigError(
                f"model folder not found: {config.path} (pass --llm hf:DIR with a local "
                "Hugging Face model folder; nsplan never downloads weights)"
            )
        self._config = config
        self._clock = clock
        self._identity = ModelIdentity("transformers", config.path.name, _fingerprint(config.path))
        self._loaded: _Loaded | None = None
        self._lock = threading.Lock()

    @property
    def identity(self) -> ModelIdentity:
        """Return the folder name and a hash of its config, tokenizer and weight file sizes."""
        return self._identity

    def _load(self) -> _Loaded:
        with self._lock:
            if self._loaded is None:
                try:
                    import torch  # type: ignore[import-not-found, unused-ignore]
                    import transformers  # type: ignore[import-not-found, unused-ignore]
                except ImportError as exc:
                    raise LLMConfigError(
                        "the hf backend needs torch and transformers: pip install 'nsplan[hf]'"
                    ) from exc
                cfg = self._config
                device = cfg.device
                if device == "auto":
                    device = "cuda" if torch.cuda.is_available() else "cpu"
                # Name the dtype explicitly: transformers 5 would otherwise keep the checkpoint's
                # (often bfloat16, slow and coarse on CPU) where transformers 4 gave float32.
                dtype = torch.float32 if cfg.dtype == "auto" else getattr(torch, cfg.dtype)
                kwargs: dict[str, Any] = {
                    "local_files_only": True,
                    _dtype_argument(transformers.__version__): dtype,
                }
                try:
                    tokenizer: Any = transformers.AutoTokenizer.from_pretrained(
                        cfg.path, local_files_only=True
                    )
                    model: Any = transformers.AutoModelForCausalLM.from_pretrained(
                        cfg.path, **kwargs
                    )
                except (OSError, ValueError) as exc:
                    raise LLMConfigError(f"transformers could not load {cfg.path}: {exc}") from exc
                model.to(device)
                model.eval()
                self._loaded = _Loaded(torch, tokenizer, model, device, _cache_argument(model))
            return self._loaded

    def close(self) -> None:
        """Drop the model; the next call loads it again."""
        with self._lock:
            self._loaded = None

    def _context_size(self, model: Any) -> int | None:
        value = getattr(model.config, "max_position_embeddings", None)
        return value if isinstance(value, int) else None

    def info(self) -> ModelInfo:
        """Describe the model (loads it)."""
        loaded = self._load()
        return ModelInfo(
            backend="hf",
            model=self._config.path.name,
            context_size=self._context_size(loaded.model),
            supports_logprobs=True,
            supports_n=True,
            multimodal=False,
            details=(("path", str(self._config.path)), ("device", loaded.device)),
        )

    def complete(self, request: LLMRequest) -> Completion:
        """Generate ``request.n`` samples, one decoding loop each."""
        if request.images:
            raise LLMConfigError("the hf backend takes no images; use a text-only request")
        loaded = self._load()
        torch, tokenizer, model = loaded.torch, loaded.tokenizer, loaded.model
        if request.is_chat:
            prompt_ids = self._chat_prompt(tokenizer, request)
        else:
            prompt_ids = [int(i) for i in tokenizer(request.prompt).input_ids]
        context = self._context_size(model)
        if context is not None and len(prompt_ids) + request.max_tokens > context:
            raise ContextOverflowError(
                f"the prompt ({len(prompt_ids)} tokens) plus max_tokens ({request.max_tokens}) "
                f"exceed the context of {context} tokens: shorten the prompt or lower max_tokens"
            )
        eos_ids = _eos_ids(model, tokenizer)
        detokenize = detokenizer(tokenizer, prompt_ids)
        # No GBNF engine here: a grammar is dropped, and every sample says so.
        dropped = (Fallback.NO_GRAMMAR,) if request.grammar is not None else ()

        start = self._clock()
        samples: list[Sample] = []
        deadline = request.deadline
        tokens = [0]

        def out_of_time() -> bool:
            return deadline is not None and deadline.passed()

        def on_token() -> None:
            tokens[0] += 1
            if request.progress is not None:
                request.progress(Progress(request.stage, tokens[0], len(samples), request.n))

        for index in request.sample_indices:
            if out_of_time():
                samples.append(Sample.not_started(index))
                continue
            past: list[Any] = [None]

            def step(ids: Sequence[int], past: list[Any] = past) -> np.ndarray:
                with torch.no_grad():
                    out = model(
                        input_ids=torch.tensor([list(ids)], device=loaded.device),
                        use_cache=True,
                        **{loaded.cache_argument: past[0]},
                    )
                past[0] = getattr(out, loaded.cache_argument)
                return np.asarray(out.logits[0, -1].float().cpu().numpy())

            seed = sample_seed(request.seed, index)
            t0 = self._clock()
            decoded = decode(
                step,
                prompt_ids,
                detokenize,
                max_tokens=request.max_tokens,
                temperature=request.temperature,
                top_p=request.top_p,
                rng=np.random.default_rng(seed),
                eos_ids=eos_ids,
                stop=request.stop,
                out_of_time=out_of_time,
                on_token=on_token,
            )
            usage = Usage(len(prompt_ids), len(decoded.tokens), self._clock() - t0)
            choice = ParsedChoice(index, decoded.text, decoded.tokens, decoded.finish_reason)
            samples.append(build_sample(choice, index, usage, fallbacks=dropped))
        frozen = tuple(samples)
        total = Usage(
            len(prompt_ids) * len(frozen),
            sum(s.usage.completion_tokens for s in frozen),
            self._clock() - start,
        )
        return Completion(frozen, total, self._config.path.name, merge_fallbacks(frozen))

    def _chat_prompt(self, tokenizer: Any, request: LLMRequest) -> list[int]:
        """Format the messages with the model's own chat template and tokenize the result.

        Rendered as text and then tokenized without added special tokens, which is what
        ``apply_chat_template(tokenize=True)`` does, but returns the same shape on every
        transformers version (4.x gives a list of ids, 5.x a BatchEncoding).
        """
        name = self._config.path.name
        if not getattr(tokenizer, "chat_template", None):
            raise LLMConfigError(
                f"{name} has no chat template (a base model?): send a raw prompt instead "
                "(nsplan llm complete --raw)"
            )
        import jinja2  # type: ignore[import-not-found, unused-ignore]  # comes with transformers

        messages = [{"role": m.role, "content": m.content} for m in request.messages]
        try:
            text = tokenizer.apply_chat_template(
                messages, add_generation_prompt=True, tokenize=False
            )
        except jinja2.TemplateError as exc:  # e.g. a template that refuses a system message
            raise ConfigError(f"the chat template of {name} rejects these messages: {exc}") from exc
        return [int(i) for i in tokenizer(str(text), add_special_tokens=False).input_ids]


@dataclass(frozen=True, slots=True)
class _Loaded:
    """What loading gives: the torch module, tokenizer, model, device and KV-cache argument."""

    torch: Any
    tokenizer: Any
    model: Any
    device: str
    cache_argument: str


def _dtype_argument(version: str) -> str:
    """Name ``from_pretrained``'s dtype argument: ``dtype`` from transformers 4.56 on.

    The older ``torch_dtype`` still works but warns on every load.
    """
    major, minor = (int(part) for part in re.findall(r"\d+", version)[:2])
    return "dtype" if (major, minor) >= (4, 56) else "torch_dtype"


def _cache_argument(model: Any) -> str:
    """Name the forward argument that carries the key/value cache.

    Newer transformers renamed ``past_key_values`` to ``cache`` (the old name warns and is due
    to go); the output attribute has the same name as the argument.
    """
    parameters = inspect.signature(model.forward).parameters
    return "cache" if "cache" in parameters else "past_key_values"


def _eos_ids(model: Any, tokenizer: Any) -> frozenset[int]:
    """Return every token id that ends a sample: the generation config's and the tokenizer's.

    Chat models often end their turn with a token (``<|im_end|>``, ``<|eot_id|>``) that only
    the generation config lists; id 0 is a valid end-of-sequence id, so test for None, not
    for truth.
    """
    found: set[int] = set()
    generation = getattr(model, "generation_config", None)
    for value in (getattr(generation, "eos_token_id", None), tokenizer.eos_token_id):
        if isinstance(value, int):
            found.add(value)
        elif isinstance(value, list | tuple):
            found.update(int(v) for v in value)
    return frozenset(found)
