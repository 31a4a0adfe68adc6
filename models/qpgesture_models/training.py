"""Shared pieces of the training commands: seeds, checkpoints with resume, metrics files.

A checkpoint (`OUT/checkpoint.pt`, rewritten atomically after every epoch) holds the model,
the optimiser, the number of finished epochs, the torch RNG state, the seed, the config, the
metric history, the training data description and the held-out split. Data order comes from
`numpy.random.default_rng([seed, epoch])`, so a resumed run sees the same crops as an
uninterrupted one; the torch RNG (codebook initialisation and dead-code resets) is restored.
"""

from __future__ import annotations

import json
import os
import random
import sys
import time
from pathlib import Path

import numpy as np
import torch


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def set_threads(n: int | None) -> None:
    if n:
        torch.set_num_threads(n)


def save_checkpoint(path: Path, state: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path) -> dict:
    # our own files; weights_only=False because they hold plain dicts/lists of config and history
    return torch.load(path, map_location="cpu", weights_only=False)


def write_json(path: Path, obj) -> None:
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1) + "\n")
    os.replace(tmp, path)


def start_run(tensors_path, out, threads, resume: bool, kind: str, label: str, config, epochs,
              overrides, config_cls, get_config, seed: int):
    """Sets the torch threads, creates `out` and loads the tensors. Returns (out, checkpoint path,
    tensors, state, config, seed): state, config and seed from OUT/checkpoint.pt when resuming and
    it exists (it must be a `kind` checkpoint of the same corpus; `epochs` still overrides), else
    no state and a fresh `config`."""
    from . import tensors as tz

    set_threads(threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.pt"
    t = tz.load(tensors_path)
    state, cfg, seed = _resume_or_new(ckpt_path, resume, kind, label, t, tensors_path, config,
                                      epochs, overrides, config_cls, get_config, seed)
    return out, ckpt_path, t, state, cfg, seed


def _resume_or_new(ckpt_path: Path, resume: bool, kind: str, label: str, t, tensors_path, config,
                   epochs, overrides, config_cls, get_config, seed: int):
    if not (resume and ckpt_path.exists()):
        return None, get_config(config, epochs=epochs, **(overrides or {})), seed
    state = load_checkpoint(ckpt_path)
    if state.get("kind") != kind:
        raise SystemExit(f"{ckpt_path} is not a {label} checkpoint")
    if state["tensors"]["sha256"] != t.corpus_sha256:
        raise SystemExit(f"{ckpt_path} was trained on corpus {state['tensors']['sha256']}, "
                         f"{tensors_path} is {t.corpus_sha256}")
    cfg = config_cls.from_dict(state["config"])
    asked = get_config(config, epochs=epochs, **(overrides or {})).to_dict()
    differ = sorted(k for k, v in asked.items()
                    if k != "epochs" and cfg.to_dict().get(k) != v)
    if differ:
        raise SystemExit(
            f"{ckpt_path} was trained with another configuration ("
            + ", ".join(f"{k}: {cfg.to_dict().get(k)!r} there, {asked[k]!r} asked" for k in differ)
            + "); remove the folder to train afresh, or resume with its configuration")
    if epochs is not None:
        cfg.epochs = epochs
    return state, cfg, state["seed"]


def restore(state: dict | None, model, opt) -> tuple[list[dict], int]:
    """Loads a checkpoint's model, optimiser and torch RNG; returns (history, finished epochs)."""
    if state is None:
        return [], 0
    model.load_state_dict(state["model"])
    opt.load_state_dict(state["optimizer"])
    torch.set_rng_state(state["torch_rng"])
    return state["history"], state["epoch"]


def end_epoch(ckpt_path: Path, state: dict, out: Path, cfg, seed: int, split: dict, metrics: dict,
              history: list[dict], timer: "Timer", epoch: int) -> bool:
    """Writes the checkpoint and OUT/metrics.json after `epoch` (0-based); True when the time
    limit stops training there (before the last epoch)."""
    save_checkpoint(ckpt_path, state)
    write_json(out / "metrics.json", {"config": cfg.to_dict(), "seed": seed, "split": split,
                                       "metrics": metrics, "history": history})
    if timer.over() and epoch + 1 < cfg.epochs:
        print(f"time limit reached after epoch {epoch + 1}", file=sys.stderr)
        return True
    return False


class Timer:
    def __init__(self, limit_minutes: float | None = None, already: float = 0.0):
        self.t0 = time.monotonic() - already
        self.limit = None if not limit_minutes else limit_minutes * 60.0

    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def over(self) -> bool:
        return self.limit is not None and self.elapsed() >= self.limit


def run_epoch(batches, batch_loss, opt, desc: str, progress: bool) -> float:
    """One pass over `batches`: a gradient step on `batch_loss(batch)` for each (a batch whose
    loss is None is skipped), with a tqdm bar of the running mean. Returns the mean loss."""
    from tqdm import tqdm

    tot, nb = 0.0, 0
    bar = tqdm(batches, desc=desc, disable=not progress, leave=False, file=sys.stderr)
    for b in bar:
        loss = batch_loss(b)
        if loss is None:
            continue
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        tot += float(loss.detach())
        nb += 1
        bar.set_postfix(loss=f"{tot / nb:.4f}")
    bar.close()
    return tot / nb if nb else float("nan")


def add_common_args(p) -> None:
    p.add_argument("--tensors", required=True, help="training tensors file (qpgesture corpus export)")
    p.add_argument("--out", required=True, help="output directory (checkpoint.pt, metrics.json)")
    p.add_argument("--config", default="small", help="configuration: small (CPU) or paper")
    p.add_argument("--epochs", type=int, default=None, help="override the configuration's epochs")
    add_run_args(p)


def add_run_args(p) -> None:
    """The arguments every trainer shares: seed, resuming, the time limit, threads, progress."""
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    p.add_argument("--time-limit", type=float, default=None, metavar="MIN",
                   help="stop after the epoch during which MIN minutes of training have passed")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--no-progress", action="store_true", help="disable tqdm progress bars")
