#!/usr/bin/env python3
"""Where the synthetic speaker's beats get lost, on the outputs of scripts/ablation.sh.

    models/.venv/bin/python scripts/beat_diagnostics.py [OUT_DIR]   (default out/ablation)

A diagnostic beside docs/EVALUATION.md (scripts/ablation.sh puts its output there), over the
held-out takes' rule beats, following a beat from the speech to the motion:

1. Audio alone: for each rule beat at time t in step k, the database position whose continuous
   audio window (the 80 log-mel bands of mel-pq's front end at the database's audio window
   times, standardised)
   is nearest the step's window, with no system involved; is there a rule beat of that position's
   take within ±150 ms of the time t maps to? Control: random offsets inside the segment, as in
   2. How far the speech's audio can tell where a source take's beats are at all.
2. Source level: the same for the position each condition's step actually played (its codes
   JSON). Control: the same for 50 random offsets inside the played 32-frame segment (numpy
   seed 1). Did matching pick segments whose beats fall where the speech's do, before decoding?
3. Motion level: the audio appropriateness of `qpgesture eval` (arm-speed peaks: Gaussian
   σ = 2 frames at 60 fps, prominence ≥ 3 cm/s, ±150 ms, 100 random beat sets, numpy seed 5),
   once with every peak and once without the peaks within 3 frames of a step join (every 32
   frames); and the mean arm speed over the 5 frames centred on each rule beat over the take's
   mean arm speed (natural motion strikes at the beat: well above 1).
The row "natural through the VQ-VAE" is the held-out take decoded from its own codes, the
ceiling of what decoding keeps.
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
sys.path.insert(0, str(REPO / "models"))
ARM = list(range(7, 15))  # RightShoulder .. LeftHand in the canonical order
CONDITIONS = ["reconstruction", "full", "no_audio", "no_text", "no_phase", "cosine", "mismatched"]
CODE_S = 8 / 60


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
    r = subprocess.run([str(REPO / "target/release/qpgesture"), "corpus", "positions", str(d),
                        "--out", str(out), "--fps", "60"], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"qpgesture corpus positions {d} failed:\n{r.stderr}")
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


def beat_speed_ratio(speeds: dict[str, np.ndarray], test: Path) -> float:
    at, mean = [], []
    for name, v in speeds.items():
        for x in beats(test / f"{name}.rules.json"):
            f = int(round(x * 60))
            if 2 <= f < len(v) - 2:
                at.append(v[f - 2:f + 3].mean())
        mean.append(v.mean())
    return float(np.mean(at) / np.mean(mean))


def logmel(wav: Path) -> np.ndarray:
    """mel-pq's front end (80 log-mel bands, 100 frames/s) of a 16 kHz WAV."""
    from scipy.io import wavfile
    from qpgesture_models.audio_melpq import numpy_logmel
    sr, w = wavfile.read(wav)
    if sr != 16000:
        raise SystemExit(f"{wav}: {sr} Hz; the synthetic speaker's WAVs are 16 kHz")
    if np.issubdtype(w.dtype, np.integer):
        info = np.iinfo(w.dtype)
        offset = (info.max + info.min + 1) / 2  # 0 for signed samples, 128 for 8-bit
        w = (w.astype(np.float64) - offset) / (info.max + 1 - offset)
    w = w.astype(np.float64)
    if w.ndim > 1:
        w = w.mean(1)
    lm = numpy_logmel(w)
    if len(lm) == 0:
        raise SystemExit(f"{wav}: shorter than one 25 ms frame")
    return lm


def window_offsets(settings: dict) -> np.ndarray:
    """The audio window's offsets from the code centre in codes, as the database samples them
    (`Settings::audio_window_offsets`; headers without the fields: the 9 code centres)."""
    n = settings.get("audio_window_samples", 9)
    per_code = settings.get("audio_samples_per_code", 1)
    return (np.arange(n) - (n - 1) / 2) / per_code


def audio_windows(lm: np.ndarray, starts: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The 80 log-mel bands at the window times (`offsets` codes from the code centre) of each
    code start."""
    from qpgesture_models.audio_melpq import HOP, WIN
    times = (starts[:, None] + 4) / 60 + CODE_S * offsets[None, :]
    idx = np.clip(np.round((times * 16000 - WIN / 2) / HOP).astype(int), 0, len(lm) - 1)
    return lm[idx].reshape(len(starts), -1)


def audio_alone(syn: Path, takes: list[str]) -> tuple[int, float, float]:
    h = header(syn / "db.qpgdb")
    offsets = window_offsets(h["settings"])
    rows, where = [], []
    for t in h["takes"]:
        if t.get("mirrored"):  # the same audio as the original
            continue
        lm = logmel(syn / "corpus" / f"{t['name']}.wav")
        for c in t["clips"]:
            starts = c["first_frame"] + 8 * np.arange(max(c["positions"] - 3, 0))
            if len(starts):
                rows.append(audio_windows(lm, starts, offsets))
                where += [(t["name"], int(f)) for f in starts]
    if not rows:
        raise SystemExit(f"{syn / 'db.qpgdb'}: no clip holds a whole step")
    db = np.concatenate(rows)
    mu, sd = db.mean(0), db.std(0) + 1e-6
    db = (db - mu) / sd
    rng = np.random.default_rng(1)
    src: dict[str, np.ndarray] = {}
    n = hits = 0
    ctrl = 0.0
    for name in takes:
        bt = beats(syn / "test" / f"{name}.rules.json")
        first = 32 * (bt * 60 // 32).astype(int)
        if len(bt) == 0:
            continue
        q = (audio_windows(logmel(syn / "test" / f"{name}.wav"), first, offsets) - mu) / sd
        for b, s0, qq in zip(bt, first, q):
            take, frame = where[int(np.argmin(((db - qq) ** 2).sum(1)))]
            if take not in src:
                src[take] = beats(syn / "corpus" / f"{take}.rules.json")
            t = frame / 60 + b - s0 / 60
            n += 1
            hits += bool(np.any(np.abs(src[take] - t) <= 0.15))
            ctrl += np.mean([np.any(np.abs(src[take] - (frame / 60 + x)) <= 0.15)
                             for x in rng.uniform(0, 32 / 60, 50)])
    if n == 0:
        raise SystemExit("no rule beats in the held-out takes")
    return n, hits / n, ctrl / n


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else REPO / "out/ablation")
    syn = out / "synth"
    test = syn / "test"
    takes = sorted(p.name[: -len(".rules.json")] for p in test.glob("*.rules.json"))
    if not takes:
        raise SystemExit(f"{test}: no held-out takes (*.rules.json); run scripts/ablation.sh first")
    print(f"{len(takes)} held-out takes: {', '.join(takes)}\n")
    n, a, ac = audio_alone(syn, takes)
    print(f"Audio alone (nearest continuous audio window in the database, no system): {n} beats, "
          f"source beat within ±150 ms {a:.3f} (control {ac:.3f})\n")
    print("| condition | beats | source beat within ±150 ms | control (random offset) | motion peaks: share (control) | without join peaks: share (control) | arm speed at beats / mean |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = [("natural", {t: test / f"{t}.bvh" for t in takes})]
        rows += [(c, {t: syn / "generated" / c / f"{t}.bvh" for t in takes}) for c in CONDITIONS
                 if (syn / "generated" / c).is_dir()]
        for cond, bvhs in rows:
            speeds = arm_speeds(Path(cond), bvhs, test, tmp)
            a, ac = motion_level(speeds, test, False)
            j, jc = motion_level(speeds, test, True)
            if cond in ("natural", "reconstruction"):
                src = "| — | — |"
                n = sum(len(beats(test / f"{t}.rules.json")) for t in takes)
            else:
                n, s, sc = source_level(syn, takes, cond)
                src = f"| {s:.3f} | {sc:.3f} |"
            label = "natural through the VQ-VAE" if cond == "reconstruction" else cond
            print(f"| {label} | {n} {src} {a:.3f} ({ac:.3f}) | {j:.3f} ({jc:.3f}) | "
                  f"{beat_speed_ratio(speeds, test):.2f} |")


if __name__ == "__main__":
    main()
