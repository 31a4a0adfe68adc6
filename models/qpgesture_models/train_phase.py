"""`qpgesture-models train-phase`: train the periodic autoencoder on rotational velocity.

    qpgesture-models train-phase --tensors corpus.safetensors --out runs/phase --config small \
        [--epochs N] [--seed S] [--resume] [--time-limit MIN] [--threads N]

Windows of 240 frames lie inside one take; the network's input normalisation (mean, std of the
velocity) is computed over the training takes. Validation: the reconstruction MSE (normalised
velocity) on evenly spaced windows of the held-out takes (tensors.split).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import tensors as tz
from .training import (Timer, add_common_args, end_epoch, restore, run_epoch, seed_everything,
                       start_run)


def register(sub) -> None:
    p = sub.add_parser("train-phase", help="train the phase autoencoder",
                       description=__doc__.split("\n\n")[0])
    add_common_args(p)
    p.set_defaults(func=run)


def val_starts(segments, window: int, count: int) -> np.ndarray:
    starts = tz.window_starts(segments, window)
    if starts.size == 0:
        raise SystemExit(f"no held-out segment holds a {window}-frame window")
    if starts.size <= count:
        return starts
    return starts[np.linspace(0, starts.size - 1, count).round().astype(np.int64)]


def evaluate(model, t: tz.Tensors, starts: np.ndarray, batch: int = 256) -> dict:
    import torch

    model.eval()
    w = model.config.window
    tot, n, amps, freqs = 0.0, 0, [], []
    with torch.no_grad():
        for b in range(0, starts.size, batch):
            x = torch.from_numpy(tz.gather(t.velocity, starts[b:b + batch], w))
            loss, p = model.loss(x)
            tot += float(loss) * x.shape[0]
            n += x.shape[0]
            amps.append(p["amplitude"])
            freqs.append(p["frequency"])
    model.train()
    a, f = torch.cat(amps), torch.cat(freqs)
    return {"val_loss": tot / max(n, 1), "val_windows": n,
            "val_amplitude_mean": a.mean(0).tolist(), "val_frequency_mean_hz": f.mean(0).tolist()}


def train(tensors_path, out, config="small", epochs=None, seed=1, resume=False, time_limit=None,
          threads=None, progress=True, config_overrides=None) -> dict:
    import torch

    from .phase import PhaseAutoencoder, PhaseConfig, get_config

    out, ckpt_path, t, state, cfg, seed = start_run(
        tensors_path, out, threads, resume, "phase", "phase", config, epochs, config_overrides,
        PhaseConfig, get_config, seed)
    if cfg.fps != t.fps:
        raise SystemExit(f"tensors are {t.fps} fps, the phase config expects {cfg.fps}")
    sp = tz.split(t, cfg.val_fraction)
    w = cfg.window
    train_starts = tz.window_starts(sp.train, w, cfg.window_stride)
    if train_starts.size == 0:
        raise SystemExit(f"no training take holds {w} frames")
    vstarts = val_starts(sp.val, w, cfg.val_windows)
    vel_train = np.concatenate([t.velocity[s:e] for s, e in sp.train])
    mean, std = vel_train.mean(0), np.maximum(vel_train.std(0), 0.01)
    seed_everything(seed)
    model = PhaseAutoencoder(cfg, mean=mean, std=std)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history, start = restore(state, model, opt)
    per_epoch = cfg.windows_per_epoch or int(train_starts.size)
    timer = Timer(time_limit)
    print(f"train-phase: config {cfg.name}, {t.n_takes} takes, {train_starts.size} training windows, "
          f"{per_epoch} per epoch, {vstarts.size} held-out windows ({sp.kind} split), "
          f"epochs {start}..{cfg.epochs}", file=sys.stderr)
    stopped_early = False
    for epoch in range(start, cfg.epochs):
        rng = np.random.default_rng([seed, epoch])
        if cfg.windows_per_epoch:
            starts = train_starts[rng.integers(0, train_starts.size, size=per_epoch)]
        else:
            starts = train_starts[rng.permutation(train_starts.size)]
        et = Timer()
        train_loss = run_epoch(
            range(0, per_epoch, cfg.batch),
            lambda b: model.loss(torch.from_numpy(tz.gather(t.velocity, starts[b:b + cfg.batch], w)))[0],
            opt, f"phase epoch {epoch + 1}/{cfg.epochs}", progress)
        rec = {"epoch": epoch + 1, "train_loss": train_loss, "seconds": et.elapsed()}
        rec.update(evaluate(model, t, vstarts))
        history.append(rec)
        print(f"epoch {epoch + 1}: train {rec['train_loss']:.4f} val {rec['val_loss']:.4f}, "
              f"{rec['seconds']:.0f} s", file=sys.stderr)
        state = {"kind": "phase", "config": cfg.to_dict(), "model": model.state_dict(),
                 "optimizer": opt.state_dict(), "epoch": epoch + 1, "seed": seed,
                 "torch_rng": torch.get_rng_state(), "history": history,
                 "tensors": t.describe(), "tensors_path": str(Path(tensors_path).resolve()),
                 "split": sp.to_dict(t), "fps": t.fps}
        if end_epoch(ckpt_path, state, out, cfg, seed, sp.to_dict(t), summary(history), history,
                     timer, epoch):
            stopped_early = True
            break
    if state is None:
        raise SystemExit(f"nothing to do: {ckpt_path} already has {start} of {cfg.epochs} epochs")
    m = summary(history)
    m["stopped_early"] = stopped_early
    return m


def summary(history) -> dict:
    last = history[-1]
    return {"val_loss": last["val_loss"], "train_loss": last["train_loss"], "epochs": last["epoch"],
            "val_windows": last["val_windows"], "train_seconds": sum(h["seconds"] for h in history)}


def run(args) -> int:
    m = train(args.tensors, args.out, config=args.config, epochs=args.epochs, seed=args.seed,
              resume=args.resume, time_limit=args.time_limit, threads=args.threads,
              progress=not args.no_progress)
    print(f"done: validation loss {m['val_loss']:.4f}, {m['train_seconds']:.0f} s of training",
          file=sys.stderr)
    return 0
