"""`qpgesture-models train-motion-ae` and `export-motion-encoder`: the FGD feature extractor.

    qpgesture-models train-motion-ae --positions positions.safetensors --out runs/motion_ae \
        [--epochs N] [--seed S] [--resume] [--time-limit MIN] [--threads N]
    qpgesture-models export-motion-encoder --checkpoint runs/motion_ae/checkpoint.pt \
        --out models/default       -> motion_encoder.onnx/.json

The positions come from `qpgesture corpus positions DIR --out F.safetensors` (motion_ae module
doc). Windows of 64 frames at 30 fps, stride 8, inside one take; the held-out takes (or the
tail of a single take) give the validation loss printed after every epoch (L1 on normalised
positions, and the mean absolute error in cm). Deterministic: seeded torch/numpy, torch's
deterministic algorithms, data order from `numpy.random.default_rng([seed, epoch])`.

The exported encoder takes raw centimetres (normalisation is inside the graph); its card's probe
is a seeded sum of sinusoids around the training mean, never corpus frames.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import cards
from .export import add_export_command
from .motion_ae import (JOINTS, POSE_DIM, MotionAEConfig, MotionAutoencoder, MotionEncoderExport,
                        load_positions, normalisation, windows_for)
from .training import (Timer, add_run_args, load_checkpoint, restore, run_epoch,
                       save_checkpoint, seed_everything, set_threads, write_json)

VERSION = "0.1.0"


def register(sub) -> None:
    p = sub.add_parser("train-motion-ae", help="train the motion autoencoder of FGD (Yoon et al. 2020)",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--positions", required=True, help="positions file (qpgesture corpus positions)")
    p.add_argument("--out", required=True, help="output directory (checkpoint.pt, metrics.json)")
    p.add_argument("--epochs", type=int, default=None, help="override the configuration's 60 epochs")
    add_run_args(p)
    p.set_defaults(func=run_train)
    add_export_command(sub, "export-motion-encoder",
                       "export the motion encoder to ONNX with its card", run_export, VERSION)


def deterministic() -> None:
    import torch

    torch.use_deterministic_algorithms(True)


def evaluate(model, xv: np.ndarray, batch: int = 256) -> dict:
    """Held-out L1 (normalised) and mean absolute error in cm, window-weighted."""
    import torch

    if xv.shape[0] == 0:
        return {"val_loss": float("nan"), "val_mae_cm": float("nan"), "val_windows": 0}
    model.eval()
    tot, cm, n = 0.0, 0.0, 0
    with torch.no_grad():
        for b in range(0, xv.shape[0], batch):
            x = torch.from_numpy(xv[b:b + batch])
            rec = model(x)
            err = (rec - model.normalise(x)).abs()
            tot += float(err.mean()) * x.shape[0]
            cm += float((err * model.in_std).mean()) * x.shape[0]
            n += x.shape[0]
    model.train()
    return {"val_loss": tot / n, "val_mae_cm": cm / n, "val_windows": n}


def train(positions_path, out, epochs=None, seed=1, resume=False, time_limit=None, threads=None,
          progress=True, config: MotionAEConfig | None = None) -> dict:
    import torch

    set_threads(threads)
    deterministic()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.pt"
    p = load_positions(positions_path)
    state = load_checkpoint(ckpt_path) if resume and ckpt_path.exists() else None
    if state is not None:
        if state.get("kind") != "motion_ae":
            raise SystemExit(f"{ckpt_path} is not a motion autoencoder checkpoint")
        if state["data"]["sha256"] != p.sha256:
            raise SystemExit(f"{ckpt_path} was trained on {state['data']['sha256']}, "
                             f"{positions_path} is {p.sha256}")
        cfg = MotionAEConfig.from_dict(state["config"])
        seed = state["seed"]
    else:
        cfg = config or MotionAEConfig()
    if epochs is not None:
        cfg.epochs = epochs
    xt, xv, split = windows_for(p, cfg)
    if xt.shape[0] < 2:
        raise SystemExit(f"{positions_path}: fewer than two {cfg.window}-frame training windows")
    mean, std = normalisation(xt, cfg.std_floor)
    seed_everything(seed)
    model = MotionAutoencoder(cfg, mean=mean, std=std)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    history, start = restore(state, model, opt)
    timer = Timer(time_limit)
    print(f"train-motion-ae: {len(p.names)} takes ({p.minutes():.1f} min at {p.fps} fps), "
          f"{xt.shape[0]} training windows, {xv.shape[0]} held-out ({split['kind']} split), "
          f"epochs {start}..{cfg.epochs}", file=sys.stderr)
    stopped_early = False
    for epoch in range(start, cfg.epochs):
        order = np.random.default_rng([seed, epoch]).permutation(xt.shape[0])
        et = Timer()

        def batch_loss(b):
            idx = order[b:b + cfg.batch]
            # batch norm needs two samples
            return model.loss(torch.from_numpy(xt[idx])) if idx.size >= 2 else None

        train_loss = run_epoch(range(0, order.size, cfg.batch), batch_loss, opt,
                               f"motion-ae epoch {epoch + 1}/{cfg.epochs}", progress)
        rec = {"epoch": epoch + 1, "train_loss": train_loss, "seconds": et.elapsed()}
        rec.update(evaluate(model, xv))
        history.append(rec)
        print(f"epoch {epoch + 1}: train {rec['train_loss']:.4f} val {rec['val_loss']:.4f} "
              f"({rec['val_mae_cm']:.2f} cm), {rec['seconds']:.1f} s", file=sys.stderr)
        state = {"kind": "motion_ae", "config": cfg.to_dict(), "model": model.state_dict(),
                 "optimizer": opt.state_dict(), "epoch": epoch + 1, "seed": seed,
                 "torch_rng": torch.get_rng_state(), "history": history, "data": p.describe(),
                 "split": split, "mean": mean, "std": std}
        save_checkpoint(ckpt_path, state)
        write_json(out / "metrics.json", {"config": cfg.to_dict(), "seed": seed, "split": split,
                                           "metrics": summary(history), "history": history})
        if timer.over() and epoch + 1 < cfg.epochs:
            print(f"time limit reached after epoch {epoch + 1}", file=sys.stderr)
            stopped_early = True
            break
    if not history:
        raise SystemExit(f"{ckpt_path}: no epoch trained")
    if start >= cfg.epochs:  # a finished run resumed: nothing to do, and not an error (reruns)
        print(f"{ckpt_path} already has {start} of {cfg.epochs} epochs", file=sys.stderr)
    m = summary(history)
    m["stopped_early"] = stopped_early
    return m


def summary(history) -> dict:
    last = history[-1]
    return {"val_loss": last["val_loss"], "val_mae_cm": last["val_mae_cm"],
            "train_loss": last["train_loss"], "epochs": last["epoch"],
            "val_windows": last["val_windows"],
            "train_seconds": round(sum(h["seconds"] for h in history), 1)}


# ---------------------------------------------------------------- export

def load_model(checkpoint):
    st = load_checkpoint(checkpoint) if not isinstance(checkpoint, dict) else checkpoint
    if st.get("kind") != "motion_ae":
        raise SystemExit(f"{checkpoint} is not a motion autoencoder checkpoint")
    m = MotionAutoencoder(MotionAEConfig.from_dict(st["config"]))
    m.load_state_dict(st["model"])
    m.eval()
    return m, st


def probe(model, batch: int = 1, seed: int = 21) -> np.ndarray:
    """Seeded sinusoids, 0.5-3 Hz, around the training mean with the training std: `[B, 64, 45]` cm."""
    c = model.config
    rng = np.random.default_rng(seed)
    t = np.arange(c.window)[:, None] / c.fps
    f = rng.uniform(0.5, 3.0, size=(batch, 1, POSE_DIM))
    ph = rng.uniform(0, 2 * np.pi, size=(batch, 1, POSE_DIM))
    x = np.sin(2 * np.pi * f * t[None] + ph) * model.in_std.numpy() + model.in_mean.numpy()
    return x.astype(np.float32)


def export_motion_encoder(checkpoint, out, version: str = VERSION, notes: str = "") -> list[Path]:
    import torch

    from .export import _compare_ort, export_onnx

    m, st = load_model(checkpoint)
    c = m.config
    out = Path(out)
    x1 = probe(m, 1)
    path = export_onnx(MotionEncoderExport(m), (torch.from_numpy(x1),), out / "motion_encoder.onnx",
                       ["positions"], ["latent"], {"positions": {0: "B"}, "latent": {0: "B"}})
    x3 = probe(m, 3, seed=22)
    with torch.no_grad():
        want = m.encode(torch.from_numpy(x3)).numpy()
    _compare_ort(path, {"positions": x3}, {"latent": want})
    h = st.get("history") or []
    metrics = summary(h) if h else {"note": "untrained"}
    card = cards.write_card(
        path, name=f"motion-encoder-{c.name}", role="motion_encoder", version=version,
        inputs=[cards.spec("positions", "float32", ["B", c.window, POSE_DIM])],
        outputs=[cards.spec("latent", "float32", ["B", c.latent_dim])],
        params={"window": c.window, "fps": c.fps, "stride": c.stride, "latent_dim": c.latent_dim,
                "joints": list(JOINTS), "units": "cm"},
        training=cards.training_section(
            data=[st["data"]],
            config={**c.to_dict(), "seed": st["seed"], "epochs_done": st["epoch"],
                    "position_mean": np.asarray(st["mean"], np.float32),
                    "position_std": np.asarray(st["std"], np.float32)},
            metrics={**metrics, "split": st.get("split", {})},
            notes=notes or "FGD feature extractor after Yoon et al. 2020 (PoseEncoderConv), trained "
                           "as an autoencoder on natural motion with qpgesture-models train-motion-ae"),
        probe_inputs={"positions": x1})
    return [path, card]


def run_train(args) -> int:
    m = train(args.positions, args.out, epochs=args.epochs, seed=args.seed, resume=args.resume,
              time_limit=args.time_limit, threads=args.threads, progress=not args.no_progress)
    print(f"done: validation loss {m['val_loss']:.4f} ({m['val_mae_cm']:.2f} cm), "
          f"{m['train_seconds']:.0f} s of training", file=sys.stderr)
    return 0


def run_export(args) -> int:
    for p in export_motion_encoder(args.checkpoint, args.out, args.version, args.notes):
        print(p)
    return 0
