#!/usr/bin/env python3
"""The synthetic speaker against real speakers: the table its parameters are fitted with.

    models/.venv/bin/python scripts/calibrate_synth.py [--minutes 4] [--seeds 1 2] \
        [--qpgesture target/release/qpgesture] [--keep DIR] [--real BVH ...]

Runs `qpgesture synth-corpus` for each seed (takes of 60 s), then measures the synthetic takes
and the real takes (default: ../shared/data/beat/2_scott_0_1_1.bvh and
../shared/data/zeggs/067_Speech_2_x_1_0.bvh; a missing one is skipped with a line saying so)
with scripts/liveliness.py, and prints one column per seed (takes pooled: speeds over all their
frames, the other measures as the mean over takes, repeated segments summed, the highest wrist the
maximum) and per real take, with the targets the synthetic takes must reach. The Hellinger row is
to the first real take (BEAT's), each synthetic take measured alone and averaged.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import liveliness as lv  # noqa: E402

REAL = [lv.REPO.parent / "shared/data/beat/2_scott_0_1_1.bvh",
        lv.REPO.parent / "shared/data/zeggs/067_Speech_2_x_1_0.bvh"]
FPS = 15.0
# (key, label, format, target text, target check or None)
ROWS = [
    ("wrist_speed_mean", "wrist speed mean, cm/s", "{:.1f}", "35 – 65", lambda v: 35 <= v <= 65),
    ("wrist_speed_p95", "wrist speed p95, cm/s", "{:.0f}", "", None),
    ("idle_right", "idle, right wrist", "{:.0%}", "< 15 %", lambda v: v < 0.15),
    ("idle_left", "idle, left wrist", "{:.0%}", "< 15 %", lambda v: v < 0.15),
    ("both_hands", "both hands moving", "{:.0%}", "≥ 60 %", lambda v: v >= 0.60),
    ("head_speed", "head speed, cm/s", "{:.1f}", "≥ 4", lambda v: v >= 4),
    ("cells_60s", "gesture-space cells, 60 s", "{:.0f}", "≥ 350", lambda v: v >= 350),
    ("repeated_1s", "repeated 1 s segments", "{:.0f}", "0", lambda v: v == 0),
    ("wrist_above_head", "highest wrist above head, cm", "{:.1f}", "≤ 15", lambda v: v <= 15),
    ("jerk_mean", "wrist jerk mean, cm/s³", "{:.0f}", "5000 – 10000",
     lambda v: 5000 <= v <= 10000),
    ("hellinger", "wrist-speed Hellinger to BEAT", "{:.3f}", "≤ 0.25", lambda v: v <= 0.25),
]

def synth_corpus(qpgesture: Path, out: Path, seed: int, minutes: float) -> list[Path]:
    run = subprocess.run([str(qpgesture), "synth-corpus", "--out", str(out), "--minutes", str(minutes),
                          "--seed", str(seed)], capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"synth-corpus --seed {seed} failed: {run.stderr.strip()}")
    return sorted(out.glob("synth_s*.bvh"))


def pooled(measures: list[dict], reference: np.ndarray | None) -> dict:
    """One column from several takes' measures (module doc)."""
    out = {k: float(np.mean([m[k] for m in measures])) for k, *_ in ROWS if k in measures[0]}
    out["repeated_1s"] = sum(m["repeated_1s"] for m in measures)
    out["wrist_above_head"] = max(m["wrist_above_head"] for m in measures)
    weights = np.array([m["seconds"] for m in measures])
    out["wrist_speed_mean"] = float(np.average([m["wrist_speed_mean"] for m in measures],
                                               weights=weights))
    out["wrist_speed_p95"] = float(np.percentile(np.concatenate([m["speeds"] for m in measures]),
                                                 95))
    if reference is not None:
        out["hellinger"] = float(np.mean([lv.hellinger(m["speed_hist"], reference)
                                          for m in measures]))
    return out


def table(columns: dict[str, dict]) -> str:
    names = list(columns)
    lines = ["| measure | target (synthetic) | " + " | ".join(names) + " |",
             "|---" * (len(names) + 2) + "|"]
    for key, label, fmt, target, check in ROWS:
        cells = []
        for n in names:
            v = columns[n].get(key)
            miss = check is not None and n.startswith("synthetic") and v is not None and not check(v)
            cells.append("–" if v is None else fmt.format(v) + (" !" if miss else ""))
        lines.append(f"| {label} | {target} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def with_speeds(pos: np.ndarray) -> dict:
    m = lv.measure(pos, FPS)
    m["speeds"] = np.concatenate([lv.speed(pos[:, lv.RIGHT_WRIST], FPS),
                                  lv.speed(pos[:, lv.LEFT_WRIST], FPS)])
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=4.0, help="minutes of synthetic takes per seed")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--qpgesture", type=Path, default=lv.default_qpgesture())
    ap.add_argument("--keep", type=Path, default=None, help="write the corpora here (else a temp dir)")
    ap.add_argument("--real", type=Path, nargs="*", default=REAL, help="real BVH takes")
    a = ap.parse_args(argv)

    real = []
    for r in a.real:
        if r.is_file():
            real.append(r)
        else:
            print(f"skip: {r} is absent, no column for it")
    real_pos = lv.eval_positions(real, FPS, a.qpgesture) if real else {}
    real_m = {name: with_speeds(p) for name, p in real_pos.items()}
    reference = next(iter(real_m.values()))["speed_hist"] if real_m else None
    columns = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = a.keep or Path(tmp)
        for seed in a.seeds:
            bvhs = synth_corpus(a.qpgesture, root / f"synth_seed{seed}", seed, a.minutes)
            pos = lv.eval_positions(bvhs, FPS, a.qpgesture)
            columns[f"synthetic seed {seed}"] = pooled([with_speeds(p) for p in pos.values()],
                                                       reference)
    for name, m in real_m.items():
        columns[name] = pooled([m], reference)
    print(f"{a.minutes:g} min per seed, positions at {FPS:g} fps; '!' marks a synthetic value "
          "outside its target")
    print(table(columns))
    return 0


if __name__ == "__main__":
    sys.exit(main())
