"""The motion autoencoder behind FGD's feature space (after Yoon et al. 2020, "Speech gesture
generation from the trimodal context of text, audio and speaker identity": the encoder of their
FGD feature extractor `EmbeddingNet`, `PoseEncoderConv`).

Input: windows of 64 frames at 30 fps of the 15 canonical joints' positions (cm, relative to the
root, heading removed), joint-major x, y, z: `[B, 64, 45]`. The encoder is Yoon's: three
conv-BN-LeakyReLU blocks (kernel 3, 3, then 4 with stride 2) and a bare kernel-3 conv to 32
channels (64 -> 62 -> 60 -> 29 -> 27 frames, 27 x 32 = 864 numbers), then
864 -> 256 -> 128 -> 32 fully connected with BN and LeakyReLU between. Trained as a plain
(non-variational) autoencoder, L1 on normalised positions, as Yoon's FGD extractor.

The decoder (training only; FGD uses the encoder) is fully connected, 32 -> 256 -> 64 x 45,
not Yoon's convolutional one (32 -> 64 -> 4 x 64 seed map, two transposed convs and two convs):
on the synthetic speaker that decoder left the right forearm and hand at the error of predicting
the mean pose (6.3 and 10.0 cm held out, against 6.2 and 10.0 cm), even when overfitting one
batch, while the same encoder with this decoder fits the arms.

The per-dimension mean and std of the training windows live in the model as buffers, so the
exported encoder (`MotionEncoderExport`) takes raw centimetres.

Positions file (written by `qpgesture corpus positions DIR --out F.safetensors`): one float32
tensor `positions/<take>` of shape `[T, 15, 3]` (or `[T, 45]`) per take; metadata `fps` (default
30), `joints` (comma-separated canonical names; another order is permuted back, a missing joint is
an error) and `units` (`cm`; `m` and `mm` are converted). Another rate is resampled to 30 fps
by linear interpolation.

Importing this module does not import torch.
"""

from __future__ import annotations

import json
import hashlib
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .tensors import JOINTS

WINDOW = 64
FPS = 30
STRIDE = 8
LATENT_DIM = 32
N_JOINTS = len(JOINTS)
POSE_DIM = 3 * N_JOINTS
UNIT_SCALE = {"cm": 1.0, "m": 100.0, "mm": 0.1}


class PositionsError(ValueError):
    pass


@dataclass
class MotionAEConfig:
    window: int = WINDOW
    fps: int = FPS
    stride: int = STRIDE
    latent_dim: int = LATENT_DIM
    decoder_hidden: int = 256
    epochs: int = 60
    batch: int = 128
    lr: float = 1e-3
    val_fraction: float = 0.1
    std_floor: float = 0.1     # cm: a dimension that hardly moves is not blown up
    name: str = "yoon2020"

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "MotionAEConfig":
        known = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        return cls(**known)


# ---------------------------------------------------------------- the positions file

@dataclass
class Positions:
    path: Path
    names: list[str]              # take names, sorted
    takes: list[np.ndarray]       # per take [T, 45] float32, cm, at `fps`
    fps: int
    source_fps: float
    sha256: str
    metadata: dict[str, str] = field(default_factory=dict)

    def minutes(self) -> float:
        return sum(t.shape[0] for t in self.takes) / self.fps / 60.0

    def describe(self) -> dict:
        """The card's `training.data` entry."""
        d = {"name": self.path.stem, "sha256": self.sha256, "format": "positions",
             "minutes": round(self.minutes(), 3), "fps": self.fps, "source_fps": self.source_fps,
             "takes": [{"name": n, "frames": int(t.shape[0])} for n, t in zip(self.names, self.takes)]}
        for k in ("seed", "source", "corpus_sha256"):
            if k in self.metadata:
                d[k] = self.metadata[k]
        return d


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for b in iter(lambda: f.read(1 << 20), b""):
            h.update(b)
    return h.hexdigest()


def resample(x: np.ndarray, src_fps: float, dst_fps: float) -> np.ndarray:
    """Linear interpolation of `[T, D]` from `src_fps` to `dst_fps`, same duration."""
    if abs(src_fps - dst_fps) < 1e-9 or x.shape[0] < 2:
        return x
    n = int(math.floor((x.shape[0] - 1) * dst_fps / src_fps)) + 1
    t = np.arange(n) * (src_fps / dst_fps)
    i0 = np.minimum(np.floor(t).astype(np.int64), x.shape[0] - 1)
    i1 = np.minimum(i0 + 1, x.shape[0] - 1)
    a = (t - i0)[:, None]
    return ((1 - a) * x[i0] + a * x[i1]).astype(np.float32)


def load_positions(path: str | Path, fps: int = FPS) -> Positions:
    """Read a positions safetensors file (module doc), resampled to `fps`."""
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise PositionsError(f"{path}: no such positions file")
    with safe_open(str(path), framework="np") as f:
        meta = dict(f.metadata() or {})
        keys = sorted(k for k in f.keys() if k.startswith("positions/"))
        raw = [(k[len("positions/"):], f.get_tensor(k)) for k in keys]
    if not raw:
        raise PositionsError(f"{path}: no `positions/<take>` tensor")
    try:
        src_fps = float(meta.get("fps", fps))
    except ValueError:
        raise PositionsError(f"{path}: metadata fps {meta.get('fps')!r} is not a number") from None
    if not src_fps > 0:
        raise PositionsError(f"{path}: metadata fps {src_fps} must be positive")
    units = meta.get("units", "cm").strip().lower()
    if units not in UNIT_SCALE:
        raise PositionsError(f"{path}: units {units!r}, expected one of {sorted(UNIT_SCALE)}")
    order = list(range(N_JOINTS))
    if meta.get("joints"):
        listed = meta["joints"].strip()
        # `qpgesture corpus positions` writes a JSON array; a comma-separated list is accepted.
        names = (json.loads(listed) if listed.startswith("[")
                 else [j.strip() for j in listed.split(",") if j.strip()])
        missing = [j for j in JOINTS if j not in names]
        if missing:
            raise PositionsError(f"{path}: metadata joints lack {missing}")
        order = [names.index(j) for j in JOINTS]
        n_file = len(names)
    else:
        n_file = N_JOINTS
    takes = []
    for name, a in raw:
        a = np.asarray(a, dtype=np.float32)
        if a.ndim == 2 and a.shape[1] == 3 * n_file:
            a = a.reshape(a.shape[0], n_file, 3)
        if a.ndim != 3 or a.shape[1:] != (n_file, 3):
            raise PositionsError(f"{path}: positions/{name} has shape {list(a.shape)}, "
                                 f"expected [T, {n_file}, 3]")
        if not np.isfinite(a).all():
            raise PositionsError(f"{path}: positions/{name} holds a non-finite value")
        a = a[:, order] * UNIT_SCALE[units]
        takes.append(resample(a.reshape(a.shape[0], POSE_DIM), src_fps, fps))
    return Positions(path=path, names=[n for n, _ in raw], takes=takes, fps=fps, source_fps=src_fps,
                     sha256=_sha256(path), metadata=meta)


# ---------------------------------------------------------------- split and windows

def _original_name(name: str) -> str:
    """A mirrored copy (`NAME_mirror`, `NAME.mirrored`, ...) belongs to `NAME`."""
    low = name.lower()
    for suf in ("_mirrored", "_mirror", ".mirrored", ".mirror", "-mirrored", "-mirror"):
        if low.endswith(suf):
            return name[: -len(suf)]
    return name


def split_takes(names: list[str], val_fraction: float) -> tuple[list[int], list[int]]:
    """(train, val) take indices, by the rule of `tensors.split`: of the `n` originals,
    `max(1, round(val_fraction * n))` evenly spaced ones are held out, mirrored copies with them.
    With one original, both lists are `[0..]` and `windows_for` splits by time instead."""
    origs = sorted({_original_name(n) for n in names})
    n = len(origs)
    if n < 2:
        return list(range(len(names))), []
    n_val = min(n - 1, max(1, int(round(val_fraction * n))))
    picked = {origs[math.floor((k + 1) * n / (n_val + 1))] for k in range(n_val)}
    val = [i for i, nm in enumerate(names) if _original_name(nm) in picked]
    train = [i for i in range(len(names)) if i not in val]
    return train, val


def take_windows(x: np.ndarray, window: int = WINDOW, stride: int = STRIDE) -> np.ndarray:
    """`[N, window, D]` windows of one take `[T, D]` starting every `stride` frames."""
    if x.shape[0] < window:
        return np.zeros((0, window, x.shape[1]), np.float32)
    starts = np.arange(0, x.shape[0] - window + 1, stride)
    return x[starts[:, None] + np.arange(window)[None, :]]


def windows_for(p: Positions, cfg: MotionAEConfig) -> tuple[np.ndarray, np.ndarray, dict]:
    """(train windows, held-out windows, split description)."""
    tr, va = split_takes(p.names, cfg.val_fraction)
    if va:
        segs_tr = [p.takes[i] for i in tr]
        segs_va = [p.takes[i] for i in va]
        kind = "take"
    else:  # one take (and its mirror): the last val_fraction of each is held out
        segs_tr, segs_va = [], []
        for t in p.takes:
            cut = t.shape[0] - int(round(t.shape[0] * cfg.val_fraction))
            segs_tr.append(t[:cut])
            segs_va.append(t[cut:])
        kind = "tail"
    w_tr = [take_windows(s, cfg.window, cfg.stride) for s in segs_tr]
    w_va = [take_windows(s, cfg.window, cfg.stride) for s in segs_va]
    empty = np.zeros((0, cfg.window, POSE_DIM), np.float32)
    xt = np.concatenate(w_tr) if w_tr else empty
    xv = np.concatenate(w_va) if w_va else empty
    desc = {"kind": kind, "val_takes": [p.names[i] for i in va], "train_windows": int(xt.shape[0]),
            "val_windows": int(xv.shape[0])}
    return xt.astype(np.float32), xv.astype(np.float32), desc


def normalisation(train_windows: np.ndarray, std_floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean and std (floored) over every frame of the training windows."""
    flat = train_windows.reshape(-1, train_windows.shape[-1]).astype(np.float64)
    return (flat.mean(0).astype(np.float32),
            np.maximum(flat.std(0), std_floor).astype(np.float32))


# ---------------------------------------------------------------- the network

def _build():
    """The torch classes, defined on first use so that importing this module stays light."""
    import torch
    from torch import nn

    def conv_bn(cin, cout, k, s=1):
        return nn.Sequential(nn.Conv1d(cin, cout, k, stride=s), nn.BatchNorm1d(cout),
                             nn.LeakyReLU(0.2, True))

    def conv_len(n: int) -> int:
        n = n - 2          # k3
        n = n - 2          # k3
        n = (n - 4) // 2 + 1  # k4 s2
        return n - 2       # k3

    class MotionEncoder(nn.Module):
        def __init__(self, dim: int, window: int, latent: int):
            super().__init__()
            self.net = nn.Sequential(conv_bn(dim, 32, 3), conv_bn(32, 64, 3), conv_bn(64, 64, 4, 2),
                                     nn.Conv1d(64, 32, 3))
            flat = 32 * conv_len(window)
            self.out = nn.Sequential(nn.Linear(flat, 256), nn.BatchNorm1d(256), nn.LeakyReLU(0.2, True),
                                     nn.Linear(256, 128), nn.BatchNorm1d(128), nn.LeakyReLU(0.2, True),
                                     nn.Linear(128, latent))

        def forward(self, x):            # [B, T, D] normalised
            return self.out(self.net(x.transpose(1, 2)).flatten(1))

    class MotionDecoder(nn.Module):
        """Fully connected (module doc: why not Yoon's convolutional decoder)."""

        def __init__(self, dim: int, window: int, latent: int, hidden: int):
            super().__init__()
            self.window, self.dim = window, dim
            self.net = nn.Sequential(nn.Linear(latent, hidden), nn.LeakyReLU(0.2, True),
                                     nn.Linear(hidden, window * dim))

        def forward(self, z):
            return self.net(z).view(z.shape[0], self.window, self.dim)   # [B, T, D]

    class MotionAutoencoder(nn.Module):
        def __init__(self, cfg: MotionAEConfig, mean=None, std=None):
            super().__init__()
            self.config = cfg
            self.encoder = MotionEncoder(POSE_DIM, cfg.window, cfg.latent_dim)
            self.decoder = MotionDecoder(POSE_DIM, cfg.window, cfg.latent_dim, cfg.decoder_hidden)
            m = torch.zeros(POSE_DIM) if mean is None else torch.as_tensor(mean, dtype=torch.float32)
            s = torch.ones(POSE_DIM) if std is None else torch.as_tensor(std, dtype=torch.float32)
            self.register_buffer("in_mean", m.clone())
            self.register_buffer("in_std", s.clone())

        def normalise(self, raw):
            return (raw - self.in_mean) / self.in_std

        def encode_normalised(self, xn):
            return self.encoder(xn)

        def encode(self, raw):
            return self.encoder(self.normalise(raw))

        def forward(self, raw):
            """Reconstruction of the normalised input."""
            return self.decoder(self.encode(raw))

        def loss(self, raw):
            """L1 between the normalised window and its reconstruction."""
            return (self.forward(raw) - self.normalise(raw)).abs().mean()

    class MotionEncoderExport(nn.Module):
        """ONNX graph `positions` [B, 64, 45] raw cm -> `latent` [B, 32]; normalisation inside."""

        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, positions):
            return self.m.encode(positions)

    return MotionAutoencoder, MotionEncoderExport


_CLASSES = None


def classes():
    global _CLASSES
    if _CLASSES is None:
        _CLASSES = _build()
    return _CLASSES


def MotionAutoencoder(cfg: MotionAEConfig, mean=None, std=None):
    return classes()[0](cfg, mean=mean, std=std)


def MotionEncoderExport(model):
    return classes()[1](model)
