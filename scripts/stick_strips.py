#!/usr/bin/env python3
"""Strips of stick figures: takes side by side, one row each, to see how they move.

    models/.venv/bin/python scripts/stick_strips.py --out docs/strips.png \
        --take "BEAT (real)=../shared/data/beat/2_scott_0_1_1.bvh@10" \
        --take "synthetic=out/synth/synth_s1_000.bvh" [--seconds 6] [--every 0.5] \
        [--qpgesture target/release/qpgesture]

Each `--take` is `LABEL=FILE.bvh[@START_SECONDS]` (default start 0; a missing file is skipped with
a line saying so). A row draws the speaker from the front (their right hand on the viewer's left)
every `--every` seconds for `--seconds`: the evaluation's 15 canonical joints (root-relative,
heading-free, `qpgesture corpus positions` at 30 fps) as bones, a circle for the head, and each
wrist's path over the interval around the figure (right wrist red, left blue), so that holds,
beats and travel show. Rows share one scale; the ground line is the root's height.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import wave
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FPS = 30.0
RIGHT_WRIST, LEFT_WRIST = 10, 14
# Canonical joints: 0 Spine .. 6 Head, 7-10 right shoulder..hand, 11-14 left shoulder..hand.
BONES = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (3, 7), (7, 8), (8, 9), (9, 10), (3, 11),
         (11, 12), (12, 13), (13, 14)]
SPACING_CM = 80.0
HEAD_RADIUS_CM = 9.0
RIGHT_COLOUR, LEFT_COLOUR = "#d62728", "#1f77b4"


def default_qpgesture() -> Path:
    return REPO / "target" / "release" / "qpgesture"


def bvh_duration(path: Path) -> float:
    """Seconds of a BVH file: its data lines (not the `Frames:` line, which BEAT gets wrong)
    times its frame time."""
    lines = Path(path).read_text().splitlines()
    for i, line in enumerate(lines):
        if line.strip().startswith("Frame Time:"):
            frame_time = float(line.split(":", 1)[1])
            frames = sum(1 for x in lines[i + 1:] if x.strip())
            return frames * frame_time
    raise ValueError(f"{path}: no 'Frame Time:' line")


def silent_wav(path: Path, seconds: float, rate: int = 16000) -> None:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(b"\0\0" * max(1, round(seconds * rate)))


def eval_positions(bvhs: list[Path], fps: float, qpgesture: Path | None = None) -> dict[str, np.ndarray]:
    """Per BVH file (keyed by its stem) the eval positions [T, 15, 3] at `fps`, computed by
    `qpgesture corpus positions` on a scratch corpus of links to the files and silent WAVs."""
    from safetensors.numpy import load_file

    qpgesture = Path(qpgesture or default_qpgesture())
    if not qpgesture.is_file():
        raise FileNotFoundError(f"{qpgesture}: build it first (cargo build --release)")
    stems = [Path(b).stem for b in bvhs]
    if len(set(stems)) != len(stems):
        raise ValueError(f"two BVH files share a name: {stems}")
    with tempfile.TemporaryDirectory() as tmp:
        corpus = Path(tmp) / "corpus"
        corpus.mkdir()
        for b in bvhs:
            b = Path(b).resolve()
            if not b.is_file():
                raise FileNotFoundError(f"{b}: no such BVH file")
            (corpus / b.name).symlink_to(b)
            silent_wav(corpus / f"{b.stem}.wav", bvh_duration(b))
        out = Path(tmp) / "positions.safetensors"
        run = subprocess.run([str(qpgesture), "corpus", "positions", str(corpus), "--out", str(out),
                              "--fps", str(fps)], capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"qpgesture corpus positions failed: {run.stderr.strip()}")
        tensors = load_file(str(out))
    return {s: np.asarray(tensors[f"positions/{s}"], dtype=np.float64) for s in stems}


def parse_take(spec: str) -> tuple[str, Path, float]:
    if "=" not in spec:
        raise ValueError(f"--take {spec!r}: expected LABEL=FILE.bvh[@START]")
    label, rest = spec.split("=", 1)
    start = 0.0
    if "@" in rest:
        rest, s = rest.rsplit("@", 1)
        start = float(s)
    return label, Path(rest), start


def figure_frames(n_frames: int, start: float, seconds: float, every: float) -> list[int]:
    """Frame indices of the figures: start, start + every, ... within the take."""
    times = np.arange(start, start + seconds + 1e-9, every)
    return [int(round(t * FPS)) for t in times if round(t * FPS) < n_frames]


def draw_row(ax, pos: np.ndarray, frames: list[int], every: float, label: str) -> None:
    from matplotlib.patches import Circle

    half = int(round(every * FPS / 2))
    for k, f in enumerate(frames):
        dx = k * SPACING_CM
        p = pos[f]
        for a, b in BONES:
            ax.plot([p[a, 0] + dx, p[b, 0] + dx], [p[a, 1], p[b, 1]], color="#333333", lw=1.6,
                    solid_capstyle="round")
        ax.plot([dx, p[0, 0] + dx], [0, p[0, 1]], color="#333333", lw=1.6)
        head = p[6] + np.array([0.0, HEAD_RADIUS_CM, 0.0])
        ax.add_patch(Circle((head[0] + dx, head[1]), HEAD_RADIUS_CM,
                            fill=False, color="#333333", lw=1.4))
        span = slice(max(0, f - half), min(len(pos), f + half + 1))
        for w, colour in ((RIGHT_WRIST, RIGHT_COLOUR), (LEFT_WRIST, LEFT_COLOUR)):
            path = pos[span, w]
            ax.plot(path[:, 0] + dx, path[:, 1], color=colour, lw=1.2, alpha=0.8)
            ax.plot([p[w, 0] + dx], [p[w, 1]], "o", color=colour, ms=2.5)
        ax.text(dx, -12, f"{f / FPS:.1f} s", ha="center", fontsize=7, color="#555555")
    ax.axhline(0, color="#bbbbbb", lw=0.8)
    ax.set_title(label, loc="left", fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlim(-SPACING_CM / 2, (len(frames) - 0.5) * SPACING_CM)
    ax.set_ylim(-18, 95)
    ax.axis("off")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--take", action="append", required=True, help="LABEL=FILE.bvh[@START]")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--every", type=float, default=0.5)
    ap.add_argument("--qpgesture", type=Path, default=None)
    a = ap.parse_args(argv)
    if not (a.seconds > 0 and a.every > 0):
        ap.error("--seconds and --every must be positive")
    takes = []
    for spec in a.take:
        label, path, start = parse_take(spec)
        if path.is_file():
            takes.append((label, path, start))
        else:
            print(f"skip: {path} is absent, no row for {label!r}")
    if not takes:
        print("no take to draw", file=sys.stderr)
        return 2
    # Files may share a stem (two corpora): position them one at a time.
    positions = [next(iter(eval_positions([p], FPS, a.qpgesture).values())) for _, p, _ in takes]

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_fig = int(a.seconds / a.every) + 1
    fig, axes = plt.subplots(len(takes), 1, figsize=(1.05 * n_fig, 1.9 * len(takes)), squeeze=False)
    for ax, (label, _, start), pos in zip(axes[:, 0], takes, positions):
        frames = figure_frames(len(pos), start, a.seconds, a.every)
        if not frames:
            raise SystemExit(f"{label}: starts after the take's end ({len(pos) / FPS:.1f} s)")
        draw_row(ax, pos, frames, a.every, label)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    plt.close(fig)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
