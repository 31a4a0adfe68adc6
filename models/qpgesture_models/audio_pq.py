"""What the k-means audio quantizers (`mel-pq`, `oww-kmeans`) share: reading training audio
(WAV files or the training-tensors file), the held-out split, fitting standardisation and
product-quantization codebooks, codebook metrics, chunked (streaming) evaluation and the card.

Held-out split: the last `val_fraction` (default 10 %) of every take's audio (of every WAV file)
is held out and never used for fitting; metrics are reported on it. Splitting every take at
its tail works the same for one take and for many.

Importing this module does not import torch.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

SAMPLE_RATE = 16000


class AudioError(Exception):
    pass


@dataclass
class AudioSet:
    """Mono 16 kHz takes (float32 in [-1, 1]) and a description of where they came from."""
    takes: list[np.ndarray]
    names: list[str]
    data: list[dict] = field(default_factory=list)  # card `training.data` entries

    @property
    def minutes(self) -> float:
        return sum(len(t) for t in self.takes) / SAMPLE_RATE / 60.0


def read_wav(path: str | Path) -> np.ndarray:
    """A WAV file (PCM 8/16/24/32-bit or IEEE float 32/64, any channels, any rate) as mono
    float32 at 16 kHz (channels averaged; other rates resampled with a polyphase filter)."""
    path = Path(path)
    raw = path.read_bytes()
    if raw[:4] != b"RIFF" or raw[8:12] != b"WAVE":
        raise AudioError(f"{path}: not a RIFF/WAVE file")
    pos, fmt, data = 12, None, None
    while pos + 8 <= len(raw):
        cid, size = raw[pos:pos + 4], int.from_bytes(raw[pos + 4:pos + 8], "little")
        body = raw[pos + 8:pos + 8 + size]
        if cid == b"fmt ":
            fmt = body
        elif cid == b"data":
            data = body
        pos += 8 + size + (size & 1)
    if fmt is None or data is None:
        raise AudioError(f"{path}: no fmt or data chunk")
    tag, ch, rate = int.from_bytes(fmt[0:2], "little"), int.from_bytes(fmt[2:4], "little"), \
        int.from_bytes(fmt[4:8], "little")
    bits = int.from_bytes(fmt[14:16], "little")
    if tag == 0xFFFE and len(fmt) >= 26:  # WAVE_FORMAT_EXTENSIBLE: the sub-format's tag
        tag = int.from_bytes(fmt[24:26], "little")
    nbytes = bits // 8
    n = len(data) // (nbytes * ch) * ch
    if tag == 3 and bits in (32, 64):
        x = np.frombuffer(data, "<f4" if bits == 32 else "<f8", count=n).astype(np.float32)
    elif tag == 1 and bits == 8:
        x = (np.frombuffer(data, np.uint8, count=n).astype(np.float32) - 128.0) / 128.0
    elif tag == 1 and bits == 16:
        x = np.frombuffer(data, "<i2", count=n).astype(np.float32) / 32768.0
    elif tag == 1 and bits == 24:
        b = np.frombuffer(data, np.uint8, count=n * 3).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        x = (np.where(v >= 1 << 23, v - (1 << 24), v)).astype(np.float32) / float(1 << 23)
    elif tag == 1 and bits == 32:
        x = np.frombuffer(data, "<i4", count=n).astype(np.float32) / float(1 << 31)
    else:
        raise AudioError(f"{path}: unsupported WAV encoding (format tag {tag}, {bits} bits)")
    x = x.reshape(-1, ch).mean(1)
    if rate != SAMPLE_RATE:
        from math import gcd

        from scipy.signal import resample_poly

        g = gcd(rate, SAMPLE_RATE)
        x = resample_poly(x.astype(np.float64), SAMPLE_RATE // g, rate // g)
    return np.ascontiguousarray(x, dtype=np.float32)


def load_wavs(paths: Sequence[str | Path]) -> AudioSet:
    files: list[Path] = []
    for p in map(Path, paths):
        files.extend(sorted(p.rglob("*.wav")) if p.is_dir() else [p])
    if not files:
        raise AudioError(f"no .wav files in {[str(p) for p in paths]}")
    files = sorted(set(files))
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    takes = [read_wav(f) for f in files]
    s = AudioSet(takes, [f.stem for f in files])
    s.data = [{"name": "wav files", "files": [f.name for f in files],
               "minutes": round(s.minutes, 3), "sha256": h.hexdigest()}]
    return s


def load_tensors(path: str | Path) -> AudioSet:
    """The `audio` of a training-tensors file (FORMATS.md), one take per distinct
    `take_audio` range (a mirrored copy shares its original's audio)."""
    from safetensors import safe_open

    path = Path(path)
    with safe_open(str(path), framework="numpy") as f:
        meta = f.metadata() or {}
        if "audio" not in f.keys() or "take_audio" not in f.keys():
            raise AudioError(f"{path}: no `audio`/`take_audio` tensors")
        audio = f.get_tensor("audio").astype(np.float32)
        ranges = f.get_tensor("take_audio").astype(np.int64)
    try:
        names = [t.get("name", f"take{i}") for i, t in enumerate(json.loads(meta.get("takes", "[]")))]
    except json.JSONDecodeError:
        names = []
    takes, seen, tnames = [], set(), []
    for i, (a, b) in enumerate(ranges.tolist()):
        if (a, b) in seen or b <= a:
            continue
        seen.add((a, b))
        takes.append(audio[a:b])
        tnames.append(names[i] if i < len(names) else f"take{i}")
    s = AudioSet(takes, tnames)
    entry = {"name": path.name, "minutes": round(s.minutes, 3),
             "sha256": _sha256(path), "corpus_sha256": meta.get("corpus_sha256", "")}
    s.data = [entry]
    return s


def _sha256(path: Path) -> str:
    from .cards import sha256_file

    return sha256_file(path)


def split_tail(s: AudioSet, val_fraction: float = 0.1) -> tuple[list[np.ndarray], list[np.ndarray]]:
    train, val = [], []
    for t in s.takes:
        cut = int(round(len(t) * (1.0 - val_fraction)))
        train.append(t[:cut])
        val.append(t[cut:])
    return train, val


# --- streaming -----------------------------------------------------------------------------

def stream(run: Callable[[np.ndarray], np.ndarray], wave_: np.ndarray, chunks: Sequence[int],
           rf: int, hop: int) -> np.ndarray:
    """What the Rust stream (src/models/audio.rs) does: append each chunk to a buffer; whenever
    it holds >= rf samples, run the graph on the `(T-1)*hop + rf` samples that its T tokens need
    and drop the first `T*hop`. Returns the
    concatenated outputs (along axis 1 of `run`'s [1, T, ...] results)."""
    buf = np.zeros(0, np.float32)
    outs, pos = [], 0
    for c in chunks:
        if pos >= len(wave_):
            break
        buf = np.concatenate([buf, wave_[pos:pos + c]])
        pos += c
        if len(buf) >= rf:
            t = (len(buf) - rf) // hop + 1
            y = run(buf[None, :(t - 1) * hop + rf])  # just the samples the t tokens need
            assert y.shape[1] == t, (y.shape, len(buf))
            outs.append(y[0])
            buf = buf[t * hop:]
    if pos < len(wave_):
        raise ValueError("chunks do not cover the waveform")
    return np.concatenate(outs, 0) if outs else np.zeros((0,), np.int64)


def run_long(run: Callable[[np.ndarray], np.ndarray], wave_: np.ndarray, rf: int, hop: int,
             seconds: float = 60.0) -> np.ndarray:
    """The batch output for a long waveform, computed in overlapping pieces (exact by the
    token rule) to bound memory. Returns [T, ...]."""
    if len(wave_) < rf:
        return np.zeros((0,), np.float32)
    per = max(1, int(seconds * SAMPLE_RATE) // hop)  # tokens per piece
    n_tok = (len(wave_) - rf) // hop + 1
    outs = []
    for t0 in range(0, n_tok, per):
        t1 = min(n_tok, t0 + per)
        outs.append(run(wave_[None, t0 * hop:(t1 - 1) * hop + rf])[0])
    return np.concatenate(outs, 0)


# --- fitting -------------------------------------------------------------------------------

def fit_standardization(x: np.ndarray, min_std: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    x = x.astype(np.float64)
    return x.mean(0).astype(np.float32), np.maximum(x.std(0), min_std).astype(np.float32)


def fit_codebooks(x: np.ndarray, splits: Sequence[tuple[int, int]], k: int, seed: int,
                  algorithm: str = "minibatch", max_frames: int = 200_000) -> list[np.ndarray]:
    """k-means codebooks per group on standardised features x [T, D] (seeded). Duplicate
    frames are dropped, then at most `max_frames` of them (a seeded random subset) are used."""
    from sklearn.cluster import KMeans, MiniBatchKMeans

    # Repeated frames (digital silence) would pull several centroids onto one point: exact
    # ties, wasted codes. Each distinct frame counts once.
    x = np.unique(np.asarray(x, np.float32), axis=0)
    if len(x) > max_frames:
        x = x[np.sort(np.random.default_rng(seed).choice(len(x), max_frames, replace=False))]
    if len(x) < k:
        raise AudioError(f"{len(x)} training frames, fewer than the {k} codes per group")
    books = []
    for j, (a, b) in enumerate(splits):
        xs = np.ascontiguousarray(x[:, a:b], dtype=np.float32)
        if algorithm == "full":
            km = KMeans(n_clusters=k, n_init=1, max_iter=100, random_state=seed + j)
        else:
            km = MiniBatchKMeans(n_clusters=k, n_init=3, batch_size=4096, max_iter=100,
                                 max_no_improvement=20, random_state=seed + j)
        km.fit(xs)
        books.append(km.cluster_centers_.astype(np.float32))
    return books


def code_metrics(tokens: np.ndarray, groups: Sequence[int]) -> dict:
    """Per group: codebook usage (fraction of codes seen) and perplexity (exp of the entropy of
    the code histogram, 1..K)."""
    out = {"tokens": int(len(tokens))}
    for j, k in enumerate(groups):
        h = np.bincount(tokens[:, j], minlength=k).astype(np.float64)
        p = h / max(h.sum(), 1.0)
        nz = p[p > 0]
        out[f"group{j}"] = {"usage": float((h > 0).sum() / k),
                            "perplexity": float(np.exp(-(nz * np.log(nz)).sum()))}
    return out


def distortion(x: np.ndarray, tokens: np.ndarray, codebooks: Sequence[np.ndarray],
               splits: Sequence[tuple[int, int]]) -> list[float]:
    """Per group: mean squared quantization error over the features' total variance
    (0 = perfect, 1 = no better than the mean)."""
    out = []
    for j, (cb, (a, b)) in enumerate(zip(codebooks, splits)):
        xs = x[:, a:b].astype(np.float64)
        err = ((xs - cb[tokens[:, j]]) ** 2).sum(1).mean()
        var = ((xs - xs.mean(0)) ** 2).sum(1).mean()
        out.append(float(err / max(var, 1e-12)))
    return out


def fit_quantizer(train: Sequence[np.ndarray], val: Sequence[np.ndarray], out: Path,
                  features_model, build_quantizer, runner, *, rf: int, hop: int,
                  splits: Sequence[tuple[int, int]], k: int, seed: int, algorithm: str,
                  max_frames: int, val_fraction: float):
    """Fits standardisation and codebooks on the features (`features_model`, run by `runner`)
    of the `train` takes, saves `build_quantizer(mean, std, books)` as OUT/audio_quantizer.onnx
    and measures it on both parts. Returns (path, features, mean, std, books, metrics)."""
    import onnx

    out.mkdir(parents=True, exist_ok=True)
    feats = runner(features_model)
    xtr = np.concatenate([run_long(feats, w, rf, hop) for w in train if len(w) >= rf], 0)
    xva = [run_long(feats, w, rf, hop) for w in val if len(w) >= rf]
    mean, std = fit_standardization(xtr)
    books = fit_codebooks((xtr - mean) / std, splits, k, seed, algorithm, max_frames)

    model = build_quantizer(mean, std, books)
    path = out / "audio_quantizer.onnx"
    onnx.save_model(model, str(path))
    quant = runner(model)
    tva = np.concatenate([run_long(quant, w, rf, hop) for w in val if len(w) >= rf], 0)
    ttr = np.concatenate([run_long(quant, w, rf, hop) for w in train if len(w) >= rf], 0)
    xva_s = (np.concatenate(xva, 0) - mean) / std
    metrics = {"held_out": code_metrics(tva, [k, k]),
               "train": code_metrics(ttr, [k, k]),
               "held_out_relative_distortion": distortion(xva_s, tva, books, splits),
               "held_out_minutes": round(sum(map(len, val)) / SAMPLE_RATE / 60, 3),
               "train_minutes": round(sum(map(len, train)) / SAMPLE_RATE / 60, 3),
               "split": f"tail: last {val_fraction:.0%} of every take held out"}
    return path, feats, mean, std, books, metrics


def write_quantizer_card(onnx_path: Path, *, name: str, kind: str, groups: Sequence[int],
                         hop: int, rf: int, data: list[dict], config: dict, metrics: dict,
                         notes: str, probe: np.ndarray) -> Path:
    from . import cards

    rate = SAMPLE_RATE // hop if SAMPLE_RATE % hop == 0 else SAMPLE_RATE / hop
    params = {"kind": kind, "sample_rate": SAMPLE_RATE, "groups": list(groups), "hop": hop,
              "receptive_field": rf, "token_rate": rate}
    return cards.write_card(
        onnx_path, name=name, role="audio_quantizer", version="0.1.0",
        inputs=[cards.spec("waveform", "float32", [1, "N"])],
        outputs=[cards.spec("tokens", "int64", [1, "T", len(groups)])],
        params=params,
        training=cards.training_section(data=data, config=config, metrics=metrics, notes=notes),
        probe_inputs={"waveform": np.asarray(probe, np.float32).reshape(1, -1)})


def min_margin(x: np.ndarray, codebooks: Sequence[np.ndarray],
               splits: Sequence[tuple[int, int]]) -> float:
    """The smallest gap between the nearest and the second-nearest code (squared distance,
    relative to the nearest + 1) over frames x [T, D]: a probe whose margin is well above float32
    rounding gives the same tokens on any CPU."""
    from .onnx_graph import numpy_pq

    _, d = numpy_pq(x, codebooks, splits)
    part = np.sort(d, axis=2)
    return float(((part[..., 1] - part[..., 0]) / (np.abs(part[..., 0]) + 1.0)).min())


def pick_probe(features: Callable[[np.ndarray], np.ndarray], codebooks, splits, n: int,
               seed: int = 0, tries: int = 50, want: float = 1e-4) -> np.ndarray:
    """A probe waveform [n] (noise bursts of varying loudness) whose tokens are not near a
    tie; `features(wave[1, n]) -> [1, T, D]` gives the standardised features."""
    best, best_m = None, -1.0
    for i in range(tries):
        rng = np.random.default_rng(seed + i)
        env = np.repeat(10.0 ** rng.uniform(-3, -0.5, n // 800 + 1), 800)[:n]
        w = (env * rng.standard_normal(n)).astype(np.float32)
        m = min_margin(features(w[None, :])[0], codebooks, splits)
        if m > best_m:
            best, best_m = w, m
        if m >= want:
            break
    return best
