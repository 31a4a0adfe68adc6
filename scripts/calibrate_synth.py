#!/usr/bin/env python3
"""The synthetic speaker against real speakers: the table its parameters are fitted with.

    models/.venv/bin/python scripts/calibrate_synth.py [--minutes 4] [--seeds 1 2] \
        [--qpgesture target/release/qpgesture] [--keep DIR] [--real BVH ...]

Runs `qpgesture synth-corpus` for each seed (takes of 60 s) and measures the synthetic takes
and the real takes (default: ../shared/data/beat/2_scott_0_1_1.bvh and
../shared/data/zeggs/067_Speech_2_x_1_0.bvh; a missing one is skipped with a line saying so)
with the liveliness section of `qpgesture eval --json` (its definitions: `src/eval/liveliness.rs`;
positions at 15 fps). It prints one column per seed and per real take, with the targets the
synthetic takes must reach. A seed's column pools its takes: the mean over takes (wrist speeds
weighted by duration), repeated segments summed, the highest wrist the maximum; its Hellinger is
that of all its takes' wrist speeds to the first real take's (BEAT's), as eval computes it. The
measuring is `measure()`; nothing else reads the motion.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REAL = [REPO.parent / "shared/data/beat/2_scott_0_1_1.bvh",
        REPO.parent / "shared/data/zeggs/067_Speech_2_x_1_0.bvh"]
# (key, label, format, target text, target check or None)
ROWS = [
    ("wrist_speed_mean", "wrist speed mean, cm/s", "{:.1f}", "35 – 65", lambda v: 35 <= v <= 65),
    ("wrist_speed_p95", "wrist speed p95, cm/s", "{:.0f}", "", None),
    ("idle_right", "idle, right wrist", "{:.0%}", "< 15 %", lambda v: v < 0.15),
    ("idle_left", "idle, left wrist", "{:.0%}", "< 15 %", lambda v: v < 0.15),
    ("both_hands", "both hands moving", "{:.0%}", "≥ 60 %", lambda v: v >= 0.60),
    ("head_speed_mean", "head speed, cm/s", "{:.1f}", "≥ 4", lambda v: v >= 4),
    ("gesture_space_cells", "gesture-space cells, 60 s", "{:.0f}", "≥ 350", lambda v: v >= 350),
    ("repeated_segments", "repeated 1 s segments", "{:.0f}", "0", lambda v: v == 0),
    ("wrist_above_head_max", "highest wrist above head, cm", "{:.1f}", "≤ 15", lambda v: v <= 15),
    ("wrist_jerk_mean", "wrist jerk mean, cm/s³", "{:.0f}", "5000 – 10000",
     lambda v: 5000 <= v <= 10000),
    ("step_max", "largest frame step, cm", "{:.2f}", "", None),
    ("wrist_speed_hellinger", "wrist-speed Hellinger to BEAT", "{:.3f}", "≤ 0.25",
     lambda v: v <= 0.25),
]


def default_qpgesture() -> Path:
    return REPO / "target" / "release" / "qpgesture"


def synth_corpus(qpgesture: Path, out: Path, seed: int, minutes: float) -> list[Path]:
    run = subprocess.run([str(qpgesture), "synth-corpus", "--out", str(out), "--minutes", str(minutes),
                          "--seed", str(seed)], capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"synth-corpus --seed {seed} failed: {run.stderr.strip()}")
    return sorted(out.glob("synth_s*.bvh"))


def measure(qpgesture: Path, natural: list[Path], generated: list[Path]) -> dict:
    """`qpgesture eval`'s liveliness section for these files."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "eval.json"
        cmd = [str(qpgesture), "eval", "--natural", *map(str, natural), "--generated",
               *map(str, generated), "--fps", "15", "--json", str(out)]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"qpgesture eval failed: {run.stderr.strip()}")
        return json.loads(out.read_text())["liveliness"]


def pooled(takes: list[dict], hellinger: float | None) -> dict:
    """One column from several takes' liveliness (module doc)."""
    takes = [t for t in takes if t is not None]
    if not takes:
        return {}
    mean = lambda k: sum(t[k] for t in takes if t.get(k) is not None) / max(  # noqa: E731
        1, sum(1 for t in takes if t.get(k) is not None))
    out = {k: mean(k) for k, *_ in ROWS if k in takes[0]}
    out["repeated_segments"] = sum(t["repeated_segments"] for t in takes)
    out["wrist_above_head_max"] = max(t["wrist_above_head_max"] for t in takes)
    out["step_max"] = max(t["step_max"] for t in takes)
    if hellinger is not None:
        out["wrist_speed_hellinger"] = hellinger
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=4.0, help="minutes of synthetic takes per seed")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--qpgesture", type=Path, default=default_qpgesture())
    ap.add_argument("--keep", type=Path, default=None, help="write the corpora here (else a temp dir)")
    ap.add_argument("--real", type=Path, nargs="*", default=REAL, help="real BVH takes")
    a = ap.parse_args(argv)
    if not a.qpgesture.is_file():
        ap.error(f"{a.qpgesture}: build it first (cargo build --release)")

    real = []
    for r in a.real:
        if r.is_file():
            real.append(r)
        else:
            print(f"skip: {r} is absent, no column for it")
    columns = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = a.keep or Path(tmp)
        for seed in a.seeds:
            bvhs = synth_corpus(a.qpgesture, root / f"synth_seed{seed}", seed, a.minutes)
            live = measure(a.qpgesture, real[:1] or bvhs[:1], bvhs)
            columns[f"synthetic seed {seed}"] = pooled(
                live["generated"], live["wrist_speed_hellinger"] if real else None)
    if real:
        for r in real:
            live = measure(a.qpgesture, real[:1], [r])
            columns[r.stem] = pooled(live["generated"], live["wrist_speed_hellinger"])
    print(f"{a.minutes:g} min per seed; liveliness of `qpgesture eval` (15 fps); '!' marks a "
          "synthetic value outside its target")
    print(table(columns))
    return 0


if __name__ == "__main__":
    sys.exit(main())
