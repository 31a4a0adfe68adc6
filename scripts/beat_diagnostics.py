#!/usr/bin/env python3
"""Where the synthetic speaker's beats get lost, on the outputs of scripts/ablation.sh.

    models/.venv/bin/python scripts/beat_diagnostics.py [OUT_DIR]   (default out/ablation)

Two measures per condition, over the held-out takes' rule beats (a diagnostic beside
docs/EVALUATION.md, not one of its metrics):

1. Source level: for each rule beat at time t, the step covering t plays database position p of
   a source take; is there a rule beat of that source take within ±150 ms of the source time
   that t maps to (p's frame + t − the step's start)? Control: the same for 50 random offsets
   inside the played 32-frame segment (numpy seed 1). This asks whether matching picked
   segments whose beats fall where the speech's do, before any decoding.
2. Motion level: the audio appropriateness of `qpgesture eval` (arm-speed peaks: Gaussian
   σ = 2 frames at 60 fps, prominence ≥ 3 cm/s, ±150 ms, 100 random beat sets, numpy seed 5),
   once with every peak and once without the peaks within 3 frames of a step join (every 32
   frames): how much of the generated motion's hits come from the joins.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from safetensors import safe_open
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

REPO = Path(__file__).resolve().parents[1]
ARM = list(range(7, 15))  # RightShoulder .. LeftHand in the canonical order
CONDITIONS = ["full", "no_audio", "no_text", "no_phase", "cosine", "mismatched"]


def header(db: Path) -> dict:
    with open(db, "rb") as f:
        prefix = f.read(32)
        n = struct.unpack("<Q", prefix[16:24])[0]
        return json.loads(f.read(n))


def beats(rules: Path) -> np.ndarray:
    r = json.loads(rules.read_text())
    return np.array([e["time"] for e in r["events"] if e.get("kind", "").startswith("beat")])


def source_level(syn: Path, takes: list[str], cond: str) -> tuple[int, float, float]:
    h = header(syn / "db.qpgdb")
    pos = {}
    for t in h["takes"]:
        for c in t["clips"]:
            for i in range(c["positions"]):
                pos[c["first_position"] + i] = (t["name"], c["first_frame"] + 8 * i)
    rng = np.random.default_rng(1)
    src: dict[str, np.ndarray] = {}
    n = hits = 0
    ctrl = 0.0
    for name in takes:
        steps = json.loads((syn / "generated" / cond / f"{name}.codes.json").read_text())
        steps = steps["steps"] if isinstance(steps, dict) else steps
        for bt in beats(syn / "test" / f"{name}.rules.json"):
            k = int(bt * 60 // 32)
            if k >= len(steps):
                continue
            take, frame = pos[steps[k]["position"]]
            if take not in src:
                src[take] = beats(syn / "corpus" / f"{take}.rules.json")
            sb = src[take]
            t = frame / 60 + bt - steps[k]["first_frame"] / 60
            n += 1
            hits += bool(np.any(np.abs(sb - t) <= 0.15))
            ctrl += np.mean([np.any(np.abs(sb - (frame / 60 + x)) <= 0.15)
                             for x in rng.uniform(0, 32 / 60, 50)])
    return n, hits / n, ctrl / n


def arm_speeds(folder: Path, bvhs: dict[str, Path], test: Path, tmp: Path) -> dict[str, np.ndarray]:
    d = tmp / folder.name
    d.mkdir()
    for name, bvh in bvhs.items():
        (d / f"{name}.bvh").symlink_to(bvh.resolve())
        for ext in (".wav", ".json"):
            (d / f"{name}{ext}").symlink_to((test / f"{name}{ext}").resolve())
    out = tmp / f"{folder.name}.safetensors"
    subprocess.run([str(REPO / "target/release/qpgesture"), "corpus", "positions", str(d), "--out",
                    str(out), "--fps", "60"], check=True, capture_output=True)
    f = safe_open(str(out), "np")
    speeds = {}
    for k in f.keys():
        p = f.get_tensor(k)[:, ARM, :]
        v = np.linalg.norm(np.diff(p, axis=0), axis=2).mean(1) * 60
        speeds[k.split("/", 1)[1]] = np.concatenate([[v[0]], v])
    return speeds


def motion_level(speeds: dict[str, np.ndarray], test: Path, drop_joins: bool):
    rng = np.random.default_rng(5)
    n = hits = 0
    ctrl = 0.0
    for name, v in speeds.items():
        b = beats(test / f"{name}.rules.json")
        pk, _ = find_peaks(gaussian_filter1d(v, 2), prominence=3)
        if drop_joins:
            phase = pk % 32
            pk = pk[(phase > 3) & (phase < 29)]
        t = pk / 60
        for x in b:
            n += 1
            hits += bool(np.any(np.abs(t - x) <= 0.15))
        dur = len(v) / 60
        for _ in range(100):
            r = rng.uniform(0, dur, len(b))
            ctrl += sum(bool(np.any(np.abs(t - x) <= 0.15)) for x in r) / 100
    return hits / n, ctrl / n


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else REPO / "out/ablation")
    syn = out / "synth"
    test = syn / "test"
    takes = sorted(p.name[: -len(".rules.json")] for p in test.glob("*.rules.json"))
    print(f"{len(takes)} held-out takes: {', '.join(takes)}\n")
    print("| condition | beats | source beat within ±150 ms | control (random offset) | motion peaks: share (control) | without join peaks: share (control) |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = [("natural", {t: test / f"{t}.bvh" for t in takes})]
        rows += [(c, {t: syn / "generated" / c / f"{t}.bvh" for t in takes}) for c in CONDITIONS
                 if (syn / "generated" / c).is_dir()]
        for cond, bvhs in rows:
            speeds = arm_speeds(Path(cond), bvhs, test, tmp)
            a, ac = motion_level(speeds, test, False)
            j, jc = motion_level(speeds, test, True)
            if cond == "natural":
                src = "| — | — |"
                n = sum(len(beats(test / f"{t}.rules.json")) for t in takes)
            else:
                n, s, sc = source_level(syn, takes, cond)
                src = f"| {s:.3f} | {sc:.3f} |"
            print(f"| {cond} | {n} {src} {a:.3f} ({ac:.3f}) | {j:.3f} ({jc:.3f}) |")


if __name__ == "__main__":
    main()
