"""LoRA fine-tuning of the embedded SmolLM2 on the CPU (``nsplan policy train``).

The base weights are the embedded GGUF file itself, de-quantised by transformers
(``from_pretrained(dir, gguf_file=...)``), so the adapter learns on exactly the Q4_1 weights
llama.cpp serves. LoRA (``peft``) on every linear layer of every block; the loss is on the
reply only (the prompt's tokens are masked), and a reply ends with the chat template's end
of turn, so the tuned model learns to stop after its plan.

The budget is a number of trained tokens (prompt and reply tokens of every sequence, the
quantity that decides CPU time); ``--hours H`` means ``H * TOKENS_PER_HOUR`` tokens, the
rate measured on this project's 2-core machine, so the same command trains the same
adapter on any machine, only slower or faster. The order of examples is a pure function of
the seed: a seeded shuffle per epoch, with the secondary tasks drawn to their token share
(``mix``). A checkpoint (adapter, optimiser, position in the stream) is written every
``checkpoint_s`` seconds and at the end; running the same command again resumes from it.
"""

from __future__ import annotations

import json
import math
import random
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError
from nsplan.policy.base_model import load_base_model
from nsplan.policy.example_file import TrainingExample, read_examples
from nsplan.policy.plan_data import PROMPTS

__all__ = ["TOKENS_PER_HOUR", "TrainConfig", "TrainResult", "load_base_model", "train"]

#: Trained tokens per hour measured on this project's machine (2 cores, r = 16, all layers).
TOKENS_PER_HOUR = 700_000
#: The modules LoRA adapts in each block (SmolLM2 is a Llama architecture).
TARGET_MODULES = ("q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj")
_IGNORE = -100


@dataclass(frozen=True, slots=True)
class TrainConfig:
    """What decides the adapter: data, budget, LoRA shape, optimiser and seed."""

    examples: Path
    out: Path
    tokens: int
    rank: int = 16
    alpha: int = 32
    dropout: float = 0.05
    lr: float = 3e-4
    warmup_steps: int = 20
    batch_tokens: int = 2048
    max_len: int = 1536
    seed: int = 0
    mix: Mapping[str, float] = field(
        default_factory=lambda: {"plan": 0.85, "decompose": 0.1, "formulate": 0.05}
    )
    threads: int = 2
    checkpoint_s: float = 600.0
    #: The plan prompt the examples were made in (the manifest's ``prompt``).
    prompt: str = "plan_policy_v1"

    def __post_init__(self) -> None:
        if self.prompt not in PROMPTS:
            raise ConfigError(f"unknown plan prompt {self.prompt!r}; known: {', '.join(PROMPTS)}")
        if self.tokens < 1:
            raise ConfigError(f"the token budget must be positive, got {self.tokens}")
        if self.threads < 1:
            raise ConfigError(f"threads must be at least 1, got {self.threads}")
        if not (math.isfinite(self.lr) and 0 < self.lr <= 1):
            raise ConfigError(f"the learning rate must lie in (0, 1], got {self.lr}")
        if self.rank < 1 or self.alpha < 1:
            raise ConfigError("rank and alpha must be positive")
        if "plan" not in self.mix or self.mix["plan"] <= 0:
            raise ConfigError("the mix needs a positive share for the plan task")

    def to_record(self) -> dict[str, Any]:
        """Return the JSON form written to the manifest (paths as strings)."""
        data = asdict(self)
        data["examples"] = str(self.examples)
        data["out"] = str(self.out)
        data["mix"] = dict(self.mix)
        return data


@dataclass(frozen=True, slots=True)
class TrainResult:
    """What a training run did: tokens, steps, final loss, wall time, where the adapter is."""

    tokens: int
    steps: int
    loss: float
    wall_time_s: float
    checkpoint: Path
    resumed_from_step: int


def encode(tok: Any, ex: TrainingExample) -> tuple[list[int], int]:
    """Return the token ids of prompt + reply + end of turn, and where the reply starts.

    The prompt is the chat template's rendering with the assistant turn opened, as
    llama.cpp renders a chat request; the reply is tokenised on its own after it.
    """
    messages = [{"role": m.role, "content": m.content} for m in ex.messages]
    prompt = tok.apply_chat_template(messages, add_generation_prompt=True, tokenize=False)
    prompt_ids = tok(prompt, add_special_tokens=False)["input_ids"]
    reply_ids = tok(ex.target + "<|im_end|>", add_special_tokens=False)["input_ids"]
    return list(prompt_ids) + list(reply_ids), len(prompt_ids)


def _stream(
    lengths: Sequence[int], tasks: Sequence[str], mix: Mapping[str, float], seed: int
) -> Iterator[int]:
    """Yield example indices forever: seeded epochs with each task at its token share."""
    by_task: dict[str, list[int]] = {}
    for i, t in enumerate(tasks):
        by_task.setdefault(t, []).append(i)
    plan_tokens = sum(lengths[i] for i in by_task.get("plan", []))
    if plan_tokens == 0:
        raise ConfigError("the training examples hold no plan example")
    rng = random.Random(seed)
    cursors = {t: 0 for t in by_task}
    orders = {t: rng.sample(ids, len(ids)) for t, ids in by_task.items()}
    while True:
        epoch = list(by_task["plan"])
        for t, ids in by_task.items():
            share = mix.get(t, 0.0)
            if t == "plan" or share <= 0:
                continue
            mean = sum(lengths[i] for i in ids) / len(ids)
            count = round(share / mix["plan"] * plan_tokens / mean)
            for _ in range(count):
                epoch.append(orders[t][cursors[t] % len(ids)])
                cursors[t] += 1
        rng.shuffle(epoch)
        yield from epoch


def _batches(
    stream: Iterator[int], lengths: Sequence[int], batch_tokens: int, window: int = 32
) -> Iterator[list[int]]:
    """Group the stream into batches of similar length, at most ``batch_tokens`` padded."""
    while True:
        chunk = sorted((next(stream) for _ in range(window)), key=lambda i: lengths[i])
        batch: list[int] = []
        for i in chunk:
            longest = max([lengths[j] for j in batch] + [lengths[i]])
            if batch and longest * (len(batch) + 1) > batch_tokens:
                yield batch
                batch = []
            batch.append(i)
        if batch:
            yield batch


def _lr(cfg: TrainConfig, step: int, done: int) -> float:
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    frac = min(done / cfg.tokens, 1.0)
    return cfg.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * frac)))


def train(
    cfg: TrainConfig,
    *,
    progress: Callable[[int, int, float, float], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> TrainResult:
    """Train (or resume) the adapter of ``cfg``; return where the final checkpoint is.

    ``progress(tokens_done, tokens_total, loss, tokens_per_s)`` is called after each step.
    """
    import torch
    from peft import LoraConfig, get_peft_model

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    examples = read_examples(cfg.examples)
    _checkpoint_state(cfg, cfg.out / "checkpoint")
    tok, base = load_base_model()
    encoded = [encode(tok, ex) for ex in examples]
    keep = [i for i, (ids, _) in enumerate(encoded) if len(ids) <= cfg.max_len]
    if not keep:
        raise ConfigError(f"no training example fits max_len {cfg.max_len} tokens")
    encoded = [encoded[i] for i in keep]
    tasks = [examples[i].task for i in keep]
    lengths = [len(ids) for ids, _ in encoded]
    lora = LoraConfig(
        r=cfg.rank,
        lora_alpha=cfg.alpha,
        lora_dropout=cfg.dropout,
        target_modules=list(TARGET_MODULES),
        task_type="CAUSAL_LM",
    )
    model = get_peft_model(base, lora)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=0.0)
    ckpt = cfg.out / "checkpoint"
    step, done, loss_ema = _resume(model, opt, cfg, ckpt)
    resumed = step
    batches = _batches(_stream(lengths, tasks, cfg.mix, cfg.seed), lengths, cfg.batch_tokens)
    for _ in range(step):  # the stream is a pure function of the seed: skip what was trained
        next(batches)
    model.train()
    start = last_save = clock()
    trained_here = 0
    while done < cfg.tokens:
        batch = next(batches)
        ids, labels, mask = _tensors([encoded[i] for i in batch], tok.pad_token_id or 0)
        for group in opt.param_groups:
            group["lr"] = _lr(cfg, step, done)
        out = model(input_ids=ids, attention_mask=mask, labels=labels)
        out.loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        opt.zero_grad(set_to_none=True)
        step += 1
        n_tokens = sum(lengths[i] for i in batch)
        done += n_tokens
        trained_here += n_tokens
        loss = float(out.loss.detach())
        loss_ema = loss if math.isnan(loss_ema) else 0.95 * loss_ema + 0.05 * loss
        now = clock()
        if progress is not None:
            progress(done, cfg.tokens, loss_ema, trained_here / max(now - start, 1e-9))
        if now - last_save >= cfg.checkpoint_s:
            _save(model, opt, ckpt, cfg, step, done, loss_ema)
            last_save = now
    _save(model, opt, ckpt, cfg, step, done, loss_ema)
    return TrainResult(done, step, loss_ema, clock() - start, ckpt, resumed)


def _checkpoint_state(cfg: TrainConfig, ckpt: Path) -> dict[str, Any] | None:
    """Read ``ckpt``'s state, None if there is none; refuse one of another configuration.

    Asked before the base model is loaded, so a refused resume costs no model load.
    """
    state_file = ckpt / "state.json"
    if not state_file.exists():
        return None
    state: dict[str, Any] = json.loads(state_file.read_text())
    if state["config"] != _comparable(cfg):
        raise ConfigError(
            f"{ckpt} was trained with another configuration; use another --out or delete it"
        )
    return state


def _resume(model: Any, opt: Any, cfg: TrainConfig, ckpt: Path) -> tuple[int, int, float]:
    """Load ``ckpt`` into the model and optimiser if it exists; return step, tokens, loss.

    A checkpoint of another configuration is refused: resuming it would train a mixture.
    """
    import torch
    from peft import set_peft_model_state_dict
    from safetensors.torch import load_file

    state = _checkpoint_state(cfg, ckpt)
    if state is None:
        return 0, 0, float("nan")
    set_peft_model_state_dict(model, load_file(str(ckpt / "adapter_model.safetensors")))
    opt.load_state_dict(torch.load(ckpt / "optimizer.pt", weights_only=True))
    return int(state["step"]), int(state["tokens"]), float(state["loss"])


def _tensors(rows: Sequence[tuple[list[int], int]], pad_id: int) -> tuple[Any, Any, Any]:
    """Pad a batch of (ids, reply start) into input ids, labels (the reply only) and mask."""
    import torch

    width = max(len(seq) for seq, _ in rows)
    ids = torch.full((len(rows), width), pad_id, dtype=torch.long)
    labels = torch.full((len(rows), width), _IGNORE, dtype=torch.long)
    mask = torch.zeros((len(rows), width), dtype=torch.long)
    for row, (seq, reply_at) in enumerate(rows):
        ids[row, : len(seq)] = torch.tensor(seq)
        labels[row, reply_at : len(seq)] = torch.tensor(seq[reply_at:])
        mask[row, : len(seq)] = 1
    return ids, labels, mask


def _comparable(cfg: TrainConfig) -> dict[str, Any]:
    data = cfg.to_record()
    for volatile in ("out", "threads", "checkpoint_s", "tokens", "examples"):
        data.pop(volatile)
    if data["prompt"] == "plan_policy_v1":  # checkpoints made before the field resume
        data.pop("prompt")
    return data


def _save(
    model: Any, opt: Any, ckpt: Path, cfg: TrainConfig, step: int, done: int, loss: float
) -> None:
    """Write the checkpoint atomically: files into a fresh folder, then one rename."""
    import shutil

    import torch
    from peft import get_peft_model_state_dict
    from safetensors.torch import save_file

    tmp = ckpt.with_name(ckpt.name + ".part")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    state = {k: v.contiguous() for k, v in get_peft_model_state_dict(model).items()}
    save_file(state, str(tmp / "adapter_model.safetensors"))
    torch.save(opt.state_dict(), tmp / "optimizer.pt")
    record = {"config": _comparable(cfg), "step": step, "tokens": done, "loss": loss}
    (tmp / "state.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    old = ckpt.with_name(ckpt.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if ckpt.exists():
        ckpt.rename(old)
    tmp.rename(ckpt)
    shutil.rmtree(old, ignore_errors=True)
