"""The training-tensors file (docs/FORMATS.md, "Training tensors"): reading, take ranges and
the held-out validation split.

Validation split (deterministic, by take): of the `n` original (non-mirrored) takes,
`n_val = max(1, round(val_fraction * n))` are held out, evenly spaced over the take order
(original take `j` for `j = floor((k + 1) * n / (n_val + 1))`, `k = 0..n_val-1`). A mirrored copy
goes wherever its original goes, so the mirror of a validation take is never trained on. A
mirrored copy is paired with its original by their shared audio range (FORMATS.md: a mirrored
copy points at its original's audio) and equal frame count, falling back to the name. With a
single original take there is nothing to hold out by take: then the last `val_fraction` of
every take's frames is held out instead (and the card's metrics say `split: "tail"`).

Importing this module does not import torch.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from safetensors import safe_open

FORMAT = "qpgesture-tensors/1"
FRAME_DIM = 135
JOINTS = ["Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head", "RightShoulder",
          "RightArm", "RightForeArm", "RightHand", "LeftShoulder", "LeftArm", "LeftForeArm",
          "LeftHand"]


class TensorsError(Exception):
    pass


Segment = tuple[int, int]  # absolute [start, end) frame range in `frames`


@dataclass
class Tensors:
    path: Path
    frames: np.ndarray        # [N, 135] f32, standardised
    velocity: np.ndarray      # [N, 135] f32, raw rotational velocity
    mean: np.ndarray          # [135]
    std: np.ndarray           # [135]
    take_frames: np.ndarray   # [n_takes + 1] i64
    clips: np.ndarray         # [n_clips, 3] i64
    metadata: dict[str, str]
    takes: list[dict]
    audio: np.ndarray | None = None       # [S] f32, only with load(..., audio=True)
    take_audio: np.ndarray | None = None  # [n_takes, 2] i64
    fps: int = 60

    @property
    def n_takes(self) -> int:
        return len(self.take_frames) - 1

    @property
    def corpus_sha256(self) -> str:
        return self.metadata.get("corpus_sha256", "")

    def take_range(self, i: int) -> Segment:
        return int(self.take_frames[i]), int(self.take_frames[i + 1])

    def clip_ranges(self, take: int | None = None) -> list[Segment]:
        return [(int(s), int(e)) for t, s, e in self.clips if take is None or int(t) == take]

    def mirrored(self, i: int) -> bool:
        return bool(self.takes[i].get("mirrored", False))

    def original_of(self) -> list[int]:
        """For each take the index of its original (itself for an original)."""
        originals = [i for i in range(self.n_takes) if not self.mirrored(i)]
        out = list(range(self.n_takes))
        for i in range(self.n_takes):
            if not self.mirrored(i):
                continue
            n_i = self.take_frames[i + 1] - self.take_frames[i]
            cands = []
            if self.take_audio is not None:
                cands = [j for j in originals
                         if tuple(self.take_audio[j]) == tuple(self.take_audio[i])
                         and self.take_frames[j + 1] - self.take_frames[j] == n_i]
            if len(cands) != 1:
                name = self.takes[i].get("name", "")
                cands = [j for j in originals if self.takes[j].get("name") == name] or \
                        [j for j in originals if name.startswith(str(self.takes[j].get("name")))]
                cands = sorted(cands, key=lambda j: -len(str(self.takes[j].get("name"))))[:1]
            if not cands:
                raise TensorsError(f"mirrored take {i} ({self.takes[i].get('name')!r}) has no original")
            out[i] = cands[0]
        return out

    def minutes(self, originals_only: bool = True) -> float:
        n = sum(e - s for i in range(self.n_takes) for s, e in [self.take_range(i)]
                if not (originals_only and self.mirrored(i)))
        return n / self.fps / 60.0

    def describe(self) -> dict:
        """The card's `training.data` entry for this file."""
        d = {"name": self.path.stem, "sha256": self.corpus_sha256, "format": self.metadata.get("format"),
             "minutes": round(self.minutes(), 3), "frames": int(self.frames.shape[0]),
             "takes": [{"name": t.get("name"), "mirrored": bool(t.get("mirrored", False)),
                        "frames": int(t.get("frames", 0))} for t in self.takes]}
        for k in ("seed", "source"):
            if k in self.metadata:
                d[k] = self.metadata[k]
        return d


def _tensor(f, name: str, required: bool = True):
    if name not in f.keys():
        if required:
            raise TensorsError(f"tensors file has no {name!r}")
        return None
    return f.get_tensor(name)


def load(path: str | Path, audio: bool = False) -> Tensors:
    """Read a training-tensors file; validates shapes and metadata."""
    path = Path(path)
    with safe_open(str(path), framework="np") as f:
        meta = dict(f.metadata() or {})
        frames = _tensor(f, "frames")
        velocity = _tensor(f, "velocity")
        mean = _tensor(f, "mean")
        std = _tensor(f, "std")
        take_frames = _tensor(f, "take_frames").astype(np.int64)
        clips = _tensor(f, "clips").astype(np.int64)
        take_audio = _tensor(f, "take_audio", required=False)
        wav = _tensor(f, "audio", required=False) if audio else None
    if meta.get("format") != FORMAT:
        raise TensorsError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    fps = int(meta.get("fps", 60))
    takes = json.loads(meta.get("takes", "[]"))
    n = frames.shape[0]
    if frames.ndim != 2 or frames.shape[1] != FRAME_DIM or velocity.shape != frames.shape:
        raise TensorsError(f"{path}: frames {frames.shape} / velocity {velocity.shape}, expected [N, 135]")
    if mean.shape != (FRAME_DIM,) or std.shape != (FRAME_DIM,):
        raise TensorsError(f"{path}: mean/std shapes {mean.shape}/{std.shape}")
    if take_frames.ndim != 1 or take_frames[0] != 0 or take_frames[-1] != n or (np.diff(take_frames) < 0).any():
        raise TensorsError(f"{path}: take_frames must rise from 0 to {n}")
    if len(takes) != len(take_frames) - 1:
        raise TensorsError(f"{path}: {len(takes)} takes in metadata, {len(take_frames) - 1} in take_frames")
    if clips.size and (clips.ndim != 2 or clips.shape[1] != 3):
        raise TensorsError(f"{path}: clips shape {clips.shape}, expected [n_clips, 3]")
    clips = clips.reshape(-1, 3)
    return Tensors(path=path, frames=np.ascontiguousarray(frames, np.float32),
                   velocity=np.ascontiguousarray(velocity, np.float32), mean=mean.astype(np.float32),
                   std=std.astype(np.float32), take_frames=take_frames, clips=clips, metadata=meta,
                   takes=takes, audio=wav,
                   take_audio=None if take_audio is None else take_audio.astype(np.int64), fps=fps)


@dataclass
class Split:
    train: list[Segment]
    val: list[Segment]
    val_takes: list[int] = field(default_factory=list)   # take indices (originals and mirrors)
    kind: str = "take"                                     # "take" or "tail"

    def to_dict(self, t: Tensors) -> dict:
        return {"kind": self.kind, "val_takes": [t.takes[i].get("name") for i in self.val_takes],
                "val_take_indices": list(self.val_takes),
                "train_frames": sum(e - s for s, e in self.train),
                "val_frames": sum(e - s for s, e in self.val)}


def split(t: Tensors, val_fraction: float = 0.1) -> Split:
    """Deterministic held-out split (see module doc)."""
    orig = t.original_of()
    originals = [i for i in range(t.n_takes) if orig[i] == i]
    n = len(originals)
    if n >= 2:
        n_val = min(n - 1, max(1, int(round(val_fraction * n))))
        picked = {originals[math.floor((k + 1) * n / (n_val + 1))] for k in range(n_val)}
        val_takes = [i for i in range(t.n_takes) if orig[i] in picked]
        train = [t.take_range(i) for i in range(t.n_takes) if orig[i] not in picked]
        val = [t.take_range(i) for i in val_takes]
        return Split(train=[s for s in train if s[1] > s[0]], val=[s for s in val if s[1] > s[0]],
                     val_takes=val_takes, kind="take")
    train, val = [], []
    for i in range(t.n_takes):
        s, e = t.take_range(i)
        cut = e - int(round((e - s) * val_fraction))
        train.append((s, cut))
        val.append((cut, e))
    return Split(train=[x for x in train if x[1] > x[0]], val=[x for x in val if x[1] > x[0]],
                 val_takes=[], kind="tail")


def window_starts(segments: Sequence[Segment], length: int, stride: int = 1) -> np.ndarray:
    """Every start `s` (step `stride`) such that `[s, s + length)` lies inside one segment."""
    out = [np.arange(s, e - length + 1, stride, dtype=np.int64) for s, e in segments if e - s >= length]
    return np.concatenate(out) if out else np.zeros(0, np.int64)


def random_crops(segments: Sequence[Segment], length: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` crop starts drawn uniformly over all valid starts."""
    starts = window_starts(segments, length)
    if starts.size == 0:
        raise TensorsError(f"no segment holds {length} frames")
    return starts[rng.integers(0, starts.size, size=count)]


def gather(x: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """[len(starts), length, D] windows of `x`."""
    idx = starts[:, None] + np.arange(length)[None, :]
    return x[idx]


def write(path: str | Path, *, frames: np.ndarray, velocity: np.ndarray, mean: np.ndarray,
          std: np.ndarray, take_frames: np.ndarray, clips: np.ndarray, takes: list[dict],
          audio: np.ndarray | None = None, take_audio: np.ndarray | None = None,
          corpus_sha256: str = "0" * 64, extra_metadata: dict[str, str] | None = None) -> Path:
    """Write a file in the FORMATS.md layout (for tests and tools; the Rust exporter is canonical)."""
    from safetensors.numpy import save_file

    n_takes = len(take_frames) - 1
    if audio is None:
        audio = np.zeros(0, np.float32)
    if take_audio is None:
        take_audio = np.zeros((n_takes, 2), np.int64)
    meta = {"format": FORMAT, "fps": "60", "sample_rate": "16000", "corpus_sha256": corpus_sha256,
            "joints": json.dumps(JOINTS), "takes": json.dumps(takes)}
    meta.update(extra_metadata or {})
    save_file({"frames": np.ascontiguousarray(frames, np.float32),
               "velocity": np.ascontiguousarray(velocity, np.float32),
               "mean": np.ascontiguousarray(mean, np.float32), "std": np.ascontiguousarray(std, np.float32),
               "take_frames": np.ascontiguousarray(take_frames, np.int64),
               "clips": np.ascontiguousarray(np.asarray(clips, np.int64).reshape(-1, 3)),
               "audio": np.ascontiguousarray(audio, np.float32),
               "take_audio": np.ascontiguousarray(take_audio, np.int64)}, str(path), metadata=meta)
    return Path(path)


def fake(path: str | Path, take_lengths: Sequence[int] = (300, 260, 240), seed: int = 0,
         mirrored: bool = True) -> Path:
    """A small file with the real layout: smooth random rotations per joint, originals then mirrors.

    For tests. Mirroring here is a stand-in (the frames are just re-used with negated velocity
    sign patterns); the layout and the original/mirror pairing are what matter.
    """
    rng = np.random.default_rng(seed)
    raws, takes, audio_ranges = [], [], []
    sample = 0
    for i, n in enumerate(take_lengths):
        t = np.arange(n) / 60.0
        # axis-angle per joint: sums of slow sinusoids
        freqs = rng.uniform(0.3, 2.0, size=(15, 3, 2))
        phases = rng.uniform(0, 2 * np.pi, size=(15, 3, 2))
        amps = rng.uniform(0.05, 0.4, size=(15, 3, 2))
        aa = (amps[None] * np.sin(2 * np.pi * freqs[None] * t[:, None, None, None] + phases[None])).sum(-1)
        raws.append(_axis_angle_to_matrix(aa).reshape(n, FRAME_DIM))
        takes.append({"name": f"take{i:02d}", "mirrored": False, "source_fps": 60, "frames": n,
                      "words": [{"text": "hello", "start": 0.1, "end": 0.4}]})
        audio_ranges.append((sample, sample + int(n / 60 * 16000)))
        sample = audio_ranges[-1][1]
    if mirrored:
        for i, n in enumerate(take_lengths):
            m = raws[i].reshape(n, 15, 3, 3).copy()
            m[..., 0, 1] *= -1; m[..., 1, 0] *= -1; m[..., 0, 2] *= -1; m[..., 2, 0] *= -1
            raws.append(m.reshape(n, FRAME_DIM))
            takes.append({**takes[i], "name": f"take{i:02d}", "mirrored": True})
            audio_ranges.append(audio_ranges[i])
    x = np.concatenate(raws).astype(np.float32)
    mean = x.mean(0)
    std = np.maximum(x.std(0), 0.01)
    lens = [r.shape[0] for r in raws]
    take_frames = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    vel = []
    for r in raws:
        v = np.diff(r, axis=0, prepend=r[:1]) * 60.0
        v[0] = v[1]
        vel.append(v)
    clips = [[i, take_frames[i], take_frames[i + 1]] for i in range(len(lens))]
    return write(path, frames=(x - mean) / std, velocity=np.concatenate(vel), mean=mean, std=std,
                 take_frames=take_frames, clips=np.asarray(clips), takes=takes,
                 audio=np.zeros(sample, np.float32), take_audio=np.asarray(audio_ranges),
                 corpus_sha256="ab" * 32, extra_metadata={"seed": str(seed)})


def _axis_angle_to_matrix(aa: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    k = aa / np.maximum(theta, 1e-12)
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    z = np.zeros_like(kx)
    K = np.stack([np.stack([z, -kz, ky], -1), np.stack([kz, z, -kx], -1), np.stack([-ky, kx, z], -1)], -2)
    th = theta[..., None]
    eye = np.eye(3)
    return eye + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def orthonormalize(m: np.ndarray) -> np.ndarray:
    """Nearest rotation (SVD) of each trailing 3×3 block."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, -1] *= d[..., None]
    return u @ vt


def joint_angle_error_deg(pred_std: np.ndarray, true_std: np.ndarray, mean: np.ndarray, std: np.ndarray) -> float:
    """Mean geodesic angle (degrees) between predicted and true joint rotations.

    Inputs are standardised [..., 135]; they are de-standardised, each 3×3 block is
    re-orthonormalised by SVD, and the angle of R_pred^T R_true is averaged over joints and frames.
    """
    p = (pred_std.reshape(-1, FRAME_DIM).astype(np.float64) * std + mean).reshape(-1, 15, 3, 3)
    t = (true_std.reshape(-1, FRAME_DIM).astype(np.float64) * std + mean).reshape(-1, 15, 3, 3)
    rp, rt = orthonormalize(p), orthonormalize(t)
    rel = np.swapaxes(rp, -1, -2) @ rt
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)).mean())
