"""`qpgesture-models plot-phase`: the learned phase channels on held-out motion, as a PNG.

    qpgesture-models plot-phase --checkpoint runs/phase/checkpoint.pt \
        --tensors corpus.safetensors --out docs/phase_channels.png [--seconds 10] [--start 0]

For every frame of a stretch of the first held-out take (the window of 240 frames centred on
it), the encoder's per-channel phase shift S (in turns, the sawtooth) and the amplitude-weighted
sinusoid A·sin 2πS (the first half of the phase manifold) are drawn, one row per channel, under
the input's rotational speed. Needs the `plot` extra: `pip install -e 'models[plot]'`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import tensors as tz


def register(sub) -> None:
    p = sub.add_parser("plot-phase", help="plot the phase channels on held-out motion (PNG)")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--tensors", required=True)
    p.add_argument("--out", required=True, help="PNG path, e.g. docs/phase_channels.png")
    p.add_argument("--seconds", type=float, default=10.0, help="length of the plotted stretch")
    p.add_argument("--start", type=float, default=0.0, help="seconds into the held-out take")
    p.set_defaults(func=run)


def phase_track(model, velocity: np.ndarray, first: int, count: int, batch: int = 128) -> dict:
    """Per-frame phase parameters for frames first..first+count of `velocity` (one take)."""
    import torch

    w = model.config.window
    starts = np.arange(first, first + count) - w // 2
    outs = []
    with torch.no_grad():
        for b in range(0, starts.size, batch):
            x = torch.from_numpy(tz.gather(velocity, starts[b:b + batch], w))
            outs.append([o.numpy() for o in model.encode(x)])
    keys = ("manifold", "amplitude", "frequency", "offset", "shift")
    return {k: np.concatenate([o[i] for o in outs]) for i, k in enumerate(keys)}


def plot(checkpoint, tensors_path, out, seconds: float = 10.0, start: float = 0.0) -> Path:
    try:
        import matplotlib
    except ModuleNotFoundError:
        raise SystemExit("plot-phase needs matplotlib: pip install -e 'models[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .export import load_phase

    model, st = load_phase(checkpoint)
    t = tz.load(tensors_path)
    if st["tensors"]["sha256"] != t.corpus_sha256:
        print(f"warning: {tensors_path} is not the corpus the checkpoint was trained on", file=sys.stderr)
    sp = tz.split(t, model.config.val_fraction)
    w = model.config.window
    segs = [s for s in sp.val if s[1] - s[0] > w]
    if not segs:
        raise SystemExit(f"no held-out segment is longer than {w} frames")
    s, e = max(segs, key=lambda x: x[1] - x[0]) if sp.kind == "tail" else segs[0]
    fps = t.fps
    lo = s + w // 2 + int(start * fps)
    hi = min(e - w // 2, lo + int(seconds * fps))
    if hi <= lo:
        raise SystemExit("the held-out take is too short for that --start")
    tr = phase_track(model, t.velocity, lo, hi - lo)
    M = model.config.channels
    time = (np.arange(lo, hi) - s) / fps
    speed = np.linalg.norm(t.velocity[lo:hi], axis=1)
    take_name = t.takes[sp.val_takes[0]]["name"] if sp.val_takes else f"frames {s}..{e}"
    fig, axes = plt.subplots(M + 1, 1, figsize=(11, 1.35 * (M + 1) + 0.6), sharex=True)
    axes[0].plot(time, speed, color="0.2", lw=0.8)
    axes[0].set_ylabel("|v|", rotation=0, ha="right")
    axes[0].set_title(f"phase channels on held-out take {take_name!r} "
                      f"(val loss {st['history'][-1]['val_loss']:.3f})" if st.get("history") else
                      f"phase channels on held-out take {take_name!r}", fontsize=10)
    for i in range(M):
        ax = axes[i + 1]
        ax.plot(time, tr["shift"][:, i], color="0.6", lw=0.8, label="S (turns)")
        ax.set_ylim(-0.55, 0.55)
        ax.set_yticks([-0.5, 0, 0.5])
        ax.set_ylabel(f"ch {i}\nF={np.median(tr['frequency'][:, i]):.2f} Hz", rotation=0, ha="right",
                      va="center", fontsize=8)
        ax2 = ax.twinx()
        ax2.plot(time, tr["manifold"][:, i], color=f"C{i % 10}", lw=1.0, label="A·sin 2πS")
        amax = float(np.abs(tr["manifold"][:, i]).max()) or 1.0
        ax2.set_ylim(-1.1 * amax, 1.1 * amax)
        ax2.tick_params(labelsize=7)
        ax.tick_params(labelsize=7)
    axes[1].legend(loc="upper left", fontsize=7, frameon=False)
    axes[-1].set_xlabel("seconds into the take")
    fig.text(0.01, 0.005, "grey: phase shift S (sawtooth, left axis); colour: amplitude-weighted "
             "sinusoid A·sin 2πS (right axis); each frame from the 240-frame window centred on it",
             fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def run(args) -> int:
    print(plot(args.checkpoint, args.tensors, args.out, args.seconds, args.start))
    return 0
