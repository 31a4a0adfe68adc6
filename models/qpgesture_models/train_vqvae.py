"""`qpgesture-models train-vqvae`: train the gesture VQ-VAE on a training-tensors file.

    qpgesture-models train-vqvae --tensors corpus.safetensors --out runs/vqvae --config small \
        [--epochs N] [--seed S] [--resume] [--time-limit MIN] [--threads N]

Writes `OUT/checkpoint.pt` after every epoch and `OUT/metrics.json` (config, split, per-epoch
history, final metrics). Validation, on the held-out takes (tensors.split): mean joint-angle
error in degrees (de-standardised, SVD re-orthonormalised, geodesic angle, over joints and
frames), L1 in standardised space, and codebook usage (perplexity, codes used).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from . import tensors as tz
from .training import Timer, add_common_args, end_epoch, restore, seed_everything, start_run

VAL_CHUNK = 3600  # frames per validation decode (a multiple of 8)


def register(sub) -> None:
    p = sub.add_parser("train-vqvae", help="train the gesture VQ-VAE",
                       description=__doc__.split("\n\n")[0])
    add_common_args(p)
    g = p.add_argument_group("overrides of the configuration (default: the configuration's)")
    g.add_argument("--codebook-size", type=int, help="codes in the codebook")
    g.add_argument("--alpha-vel", type=float, help="weight of the velocity reconstruction term")
    g.add_argument("--alpha-acc", type=float, help="weight of the acceleration reconstruction term")
    g.add_argument("--crops-per-epoch", type=float,
                   help="crops per epoch, as a multiple of train frames / crop")
    g.add_argument("--val-fraction", type=float, help="share of the takes held out for validation")
    g.add_argument("--reset-threshold", type=float,
                   help="a code whose EMA count of assignments per batch falls below this is reset")
    p.set_defaults(func=run)


OVERRIDES = ("codebook_size", "alpha_vel", "alpha_acc", "crops_per_epoch", "val_fraction",
             "reset_threshold")


def evaluate(model, t: tz.Tensors, segments, chunk: int = VAL_CHUNK) -> dict:
    """Held-out reconstruction metrics over whole segments (decoded in chunks of `chunk` frames)."""
    import torch
    from .vqvae import perplexity

    model.eval()
    preds, trues, idxs = [], [], []
    with torch.no_grad():
        for s, e in segments:
            n = (e - s) // 8 * 8
            for a in range(0, n, chunk):
                b = min(a + chunk, n)
                x = torch.from_numpy(t.frames[s + a:s + b])[None]
                recon, idx, _ = model(x)
                preds.append(recon[0].numpy())
                trues.append(x[0].numpy())
                idxs.append(idx.reshape(-1))
    model.train()
    if not preds:
        return {}
    p, y = np.concatenate(preds), np.concatenate(trues)
    idx = torch.cat(idxs)
    ppl, used = perplexity(idx, model.config.codebook_size)
    return {"val_angle_deg": tz.joint_angle_error_deg(p, y, t.mean, t.std),
            "val_l1": float(np.abs(p - y).mean()),
            "val_perplexity": ppl, "val_codes_used": used, "val_frames": int(p.shape[0])}


def train(tensors_path, out, config="small", epochs=None, seed=1, resume=False, time_limit=None,
          threads=None, progress=True, config_overrides=None) -> dict:
    import torch
    from tqdm import tqdm

    from .vqvae import VQVAE, VQVAEConfig, get_config, perplexity

    out, ckpt_path, t, state, cfg, seed = start_run(
        tensors_path, out, threads, resume, "vqvae", "VQ-VAE", config, epochs, config_overrides,
        VQVAEConfig, get_config, seed)
    sp = tz.split(t, cfg.val_fraction)
    seed_everything(seed)
    model = VQVAE(cfg)
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=cfg.lr,
                           betas=tuple(cfg.betas))
    history, start = restore(state, model, opt)
    baseline = state["baseline"] if state is not None else {
        "val_angle_deg_mean_pose": tz.joint_angle_error_deg(
            np.zeros_like(t.frames[:1]).repeat(sum(e - s for s, e in sp.val), 0),
            np.concatenate([t.frames[s:e] for s, e in sp.val]), t.mean, t.std)}
    crop = cfg.crop
    if crop % 8:
        raise SystemExit("crop must be a multiple of 8")
    train_frames = sum(e - s for s, e in sp.train)
    n_crops = max(cfg.batch, int(cfg.crops_per_epoch * train_frames / crop))
    timer = Timer(time_limit)
    print(f"train-vqvae: config {cfg.name}, {t.n_takes} takes, {train_frames} train / "
          f"{sum(e - s for s, e in sp.val)} held-out frames ({sp.kind} split), {n_crops} crops of "
          f"{crop} per epoch, epochs {start}..{cfg.epochs}, context_codes {model.context_codes()}",
          file=sys.stderr)
    stopped_early = False
    for epoch in range(start, cfg.epochs):
        lr = cfg.lr * (cfg.lr_min_ratio + (1 - cfg.lr_min_ratio) * 0.5 * (1 + math.cos(math.pi * epoch / max(1, cfg.epochs))))
        for g in opt.param_groups:
            g["lr"] = lr
        rng = np.random.default_rng([seed, epoch])
        starts = tz.random_crops(sp.train, crop, n_crops, rng)
        sums = {k: 0.0 for k in ("loss", "rec", "vel", "acc", "codebook", "commit")}
        resets, nb, idxs = 0, 0, []
        et = Timer()
        bar = tqdm(range(0, n_crops, cfg.batch), desc=f"vqvae epoch {epoch + 1}/{cfg.epochs}",
                   disable=not progress, leave=False, file=sys.stderr)
        for b in bar:
            x = torch.from_numpy(tz.gather(t.frames, starts[b:b + cfg.batch], crop))
            loss, terms, idx, r = model.loss(x)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            for k in sums:
                sums[k] += float(terms[k].detach())
            resets += r
            nb += 1
            idxs.append(idx.reshape(-1))
            bar.set_postfix(loss=f"{sums['loss'] / nb:.4f}", rec=f"{sums['rec'] / nb:.4f}")
        bar.close()
        ppl, used = perplexity(torch.cat(idxs), cfg.codebook_size)
        rec = {"epoch": epoch + 1, "lr": lr, **{f"train_{k}": v / nb for k, v in sums.items()},
               "train_perplexity": ppl, "train_codes_used": used, "code_resets": resets,
               "seconds": et.elapsed()}
        rec.update(evaluate(model, t, sp.val))
        history.append(rec)
        print(f"epoch {epoch + 1}: loss {rec['train_loss']:.4f} rec {rec['train_rec']:.4f} "
              f"val {rec.get('val_angle_deg', float('nan')):.3f} deg, perplexity "
              f"{rec.get('val_perplexity', 0):.1f}, used {rec.get('val_codes_used', 0)}/{cfg.codebook_size}, "
              f"resets {resets}, {rec['seconds']:.0f} s", file=sys.stderr)
        state = {"kind": "vqvae", "config": cfg.to_dict(), "model": model.state_dict(),
                 "optimizer": opt.state_dict(), "epoch": epoch + 1, "seed": seed,
                 "torch_rng": torch.get_rng_state(), "history": history,
                 "tensors": t.describe(), "tensors_path": str(Path(tensors_path).resolve()),
                 "split": sp.to_dict(t), "mean": t.mean, "std": t.std, "fps": t.fps,
                 "baseline": baseline, "context_codes": model.context_codes()}
        if end_epoch(ckpt_path, state, out, cfg, seed, sp.to_dict(t),
                     summary(history, baseline, cfg), history, timer, epoch):
            stopped_early = True
            break
    if state is None:
        raise SystemExit(f"nothing to do: {ckpt_path} already has {start} of {cfg.epochs} epochs")
    m = summary(history, baseline, cfg)
    m["stopped_early"] = stopped_early
    return m


def summary(history, baseline, cfg) -> dict:
    last = history[-1]
    keys = ("val_angle_deg", "val_l1", "val_perplexity", "val_codes_used", "train_loss",
            "train_rec", "train_perplexity", "train_codes_used")
    m = {k: last[k] for k in keys if k in last}
    m.update(baseline)
    m["epochs"] = last["epoch"]
    m["train_seconds"] = sum(h["seconds"] for h in history)
    m["codebook_size"] = cfg.codebook_size
    return m


def run(args) -> int:
    m = train(args.tensors, args.out, config=args.config, epochs=args.epochs, seed=args.seed,
              resume=args.resume, time_limit=args.time_limit, threads=args.threads,
              progress=not args.no_progress,
              config_overrides={k: getattr(args, k) for k in OVERRIDES
                                if getattr(args, k, None) is not None})
    print(f"done: held-out joint-angle error {m.get('val_angle_deg', float('nan')):.3f} deg "
          f"(mean pose: {m['val_angle_deg_mean_pose']:.3f}), perplexity {m.get('val_perplexity', 0):.1f}, "
          f"{m['train_seconds']:.0f} s of training", file=sys.stderr)
    return 0
