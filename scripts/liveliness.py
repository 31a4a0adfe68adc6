#!/usr/bin/env python3
"""How lively a motion is: the measures the synthetic speaker is calibrated with.

Imported by scripts/calibrate_synth.py and scripts/stick_strips.py; run alone it prints the
measures of BVH files:

    models/.venv/bin/python scripts/liveliness.py FILE.bvh [FILE.bvh ...] [--qpgesture BIN]

Positions are `qpgesture corpus positions`' (the evaluation's: the 15 canonical joints in cm,
relative to the root and without its heading), here resampled to 15 fps. Per take:

- wrist speed: |p(t+1) - p(t)| * fps of both wrists (RightHand, LeftHand), pooled; mean, p95;
- idle: per wrist, the share of frames where it moves under 5 cm/s;
- both hands: of the frames where either wrist moves (>= 5 cm/s), the share where both do;
- head speed: the Head joint's mean speed;
- gesture space: the 5 cm cells (floor(p / 5) per axis) either wrist visits in the first 60 s;
- repeated 1 s segments: 1 s windows (both wrists' positions, starting every 1 s) whose nearest
  window starting at least 1 s away, anywhere in the take, is under 1 cm apart (RMS over the
  window's frames and both wrists of the 3-d distance);
- wrist above head: the highest wrist height minus the Head joint's, same frame (cm);
- jerk: the mean |third difference| * fps^3 of both wrists (cm/s^3);
- the wrist-speed histogram (2 cm/s bins up to 400 cm/s, one overflow bin) for the Hellinger
  distance between two takes: sqrt(1 - sum(sqrt(p * q))).

The measuring part (`measure`, `hellinger`) reads only arrays; `eval_positions` is the one place
that runs qpgesture.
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
HEAD, RIGHT_WRIST, LEFT_WRIST = 6, 10, 14
IDLE_CM_S = 5.0
CELL_CM = 5.0
SPACE_SECONDS = 60.0
BIN_CM_S = 2.0
MAX_CM_S = 400.0
REPEAT_RMS_CM = 1.0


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


def speed(p: np.ndarray, fps: float) -> np.ndarray:
    """Per frame step, the speed (cm/s) of a [T, 3] path: T - 1 values."""
    return np.linalg.norm(np.diff(p, axis=0), axis=1) * fps


def speed_histogram(speeds: np.ndarray) -> np.ndarray:
    bins = int(MAX_CM_S / BIN_CM_S)
    idx = np.minimum((speeds / BIN_CM_S).astype(int), bins)
    h = np.bincount(idx, minlength=bins + 1).astype(float)
    return h / max(h.sum(), 1.0)


def hellinger(p: np.ndarray, q: np.ndarray) -> float:
    return float(np.sqrt(max(0.0, 1.0 - np.sum(np.sqrt(p * q)))))


def repeated_segments(wrists: np.ndarray, fps: float) -> int:
    """1 s windows (starting every 1 s) with another window >= 1 s away (any start) under
    REPEAT_RMS_CM apart."""
    n = int(round(fps))
    t = len(wrists)
    if t < 2 * n:
        return 0
    flat = wrists.reshape(t, -1)
    windows = np.stack([flat[k:k + n].ravel() for k in range(t - n + 1)])
    count = 0
    for a in range(0, t - n + 1, n):
        far = np.abs(np.arange(len(windows)) - a) >= n
        d = np.sqrt(3 * np.mean((windows[far] - windows[a]) ** 2, axis=1))  # RMS point distance
        if far.any() and d.min() < REPEAT_RMS_CM:
            count += 1
    return count


def measure(pos: np.ndarray, fps: float) -> dict:
    """The measures of one take's positions [T, 15, 3] (cm) at `fps` (module doc)."""
    if pos.ndim != 3 or pos.shape[1:] != (15, 3) or len(pos) < 4:
        raise ValueError(f"positions must be [T >= 4, 15, 3], got {pos.shape}")
    right, left, head = pos[:, RIGHT_WRIST], pos[:, LEFT_WRIST], pos[:, HEAD]
    vr, vl = speed(right, fps), speed(left, fps)
    both = np.concatenate([vr, vl])
    moving_r, moving_l = vr >= IDLE_CM_S, vl >= IDLE_CM_S
    either = moving_r | moving_l
    first = pos[: int(round(SPACE_SECONDS * fps))]
    cells = set()
    for w in (RIGHT_WRIST, LEFT_WRIST):
        cells.update(map(tuple, np.floor(first[:, w] / CELL_CM).astype(int)))
    jerk = [np.linalg.norm(np.diff(w, n=3, axis=0), axis=1) * fps ** 3 for w in (right, left)]
    return {
        "seconds": len(pos) / fps,
        "wrist_speed_mean": float(both.mean()),
        "wrist_speed_p95": float(np.percentile(both, 95)),
        "idle_right": float(1 - moving_r.mean()),
        "idle_left": float(1 - moving_l.mean()),
        "both_hands": float((moving_r & moving_l).sum() / max(either.sum(), 1)),
        "head_speed": float(speed(head, fps).mean()),
        "cells_60s": len(cells),
        "repeated_1s": repeated_segments(np.stack([right, left], axis=1), fps),
        "wrist_above_head": float(max((right[:, 1] - head[:, 1]).max(),
                                      (left[:, 1] - head[:, 1]).max())),
        "jerk_mean": float(np.concatenate(jerk).mean()),
        "speed_hist": speed_histogram(both),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bvh", nargs="+", type=Path)
    ap.add_argument("--qpgesture", type=Path, default=None)
    ap.add_argument("--fps", type=float, default=15.0)
    a = ap.parse_args(argv)
    for name, pos in eval_positions(a.bvh, a.fps, a.qpgesture).items():
        m = measure(pos, a.fps)
        m.pop("speed_hist")
        print(name, {k: round(v, 3) if isinstance(v, float) else v for k, v in m.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
