"""`mel-pq`, the default audio quantizer: log-mel frames product-quantized by k-means, all of it
in one ONNX graph `waveform f32 [1, N] -> tokens i64 [1, T, 2]`.

Per token `t` (100 tokens/s), from samples `[160 t, 160 t + 400)` only (valid framing, no
padding: `T = floor((N - 400) / 160) + 1`, none below 400 samples):
1. periodic Hann window of 400 samples (25 ms), zero-padded to a 512-point DFT: a Conv1d with a
   fixed [cos; sin] basis of 257 + 257 rows, stride 160 (the STFT op is not used);
2. power spectrum `re^2 + im^2`, 80 mel filters 0-8000 Hz (Slaney mel scale and Slaney area
   normalisation, librosa's defaults), `log(1e-6 + mel)`;
3. per-dimension standardisation `(x - mean) / std` with corpus constants baked in;
4. two groups, mel bands 0-39 and 40-79 (the low and the high half of the spectrum), each
   quantized to the nearest of K k-means centroids (squared Euclidean distance; ArgMin).

K is 16 by default, not vq-wav2vec's 320: the matcher compares windows of folded token pairs by
Levenshtein distance, which only counts exact symbol matches. With 320 × 320 symbols a window
shares one or two symbols with its nearest database window; with 16 × 16 the distance ranks
windows by how alike they sound. Measured on 8 of the synthetic speaker's held-out takes (9 code
centres a window): the audio candidate's segment had a beat where the speech has one +0.20
above a random offset in it with 16 codes, +0.145 with 320 (a study of the evaluation issue's
notes, not on a docs page). `--codes 320` gives the paper's size.

`fit-mel-pq` fits the constants and centroids on corpus speech (training-tensors `audio`, or
WAV files), holds the last 10 % of every take out and reports codebook usage and perplexity per
group on it in the card.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from . import audio_pq as apq
from . import onnx_graph as og

NAME = "mel-pq"
SR = 16000
WIN = 400
HOP = 160
N_FFT = 512
N_MELS = 80
F_MIN, F_MAX = 0.0, 8000.0
EPS = 1e-6
K = 16
SPLITS = [(0, 40), (40, 80)]


# --- the fixed front end, in numpy ---------------------------------------------------------

def hann(n: int = WIN) -> np.ndarray:
    """Periodic Hann window (torch.hann_window / scipy 'hann', sym=False)."""
    return 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)


def _hz_to_mel(f):
    f = np.asarray(f, np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    logstep = np.log(6.4) / 27.0
    return np.where(f >= min_log_hz, min_log_hz / f_sp + np.log(np.maximum(f, 1e-10) / min_log_hz)
                    / logstep, f / f_sp)


def _mel_to_hz(m):
    m = np.asarray(m, np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    min_log_mel, logstep = min_log_hz / f_sp, np.log(6.4) / 27.0
    return np.where(m >= min_log_mel, min_log_hz * np.exp(logstep * (m - min_log_mel)), f_sp * m)


def mel_filters(sr: int = SR, n_fft: int = N_FFT, n_mels: int = N_MELS, fmin: float = F_MIN,
                fmax: float = F_MAX) -> np.ndarray:
    """[n_mels, n_fft//2 + 1] triangular filters, Slaney scale and area normalisation
    (librosa.filters.mel(htk=False, norm='slaney'))."""
    fft_f = np.linspace(0, sr / 2, n_fft // 2 + 1)
    mel_f = _mel_to_hz(np.linspace(_hz_to_mel(fmin), _hz_to_mel(fmax), n_mels + 2))
    fdiff = np.diff(mel_f)
    ramps = mel_f[:, None] - fft_f[None, :]
    w = np.zeros((n_mels, len(fft_f)))
    for i in range(n_mels):
        lower = -ramps[i] / fdiff[i]
        upper = ramps[i + 2] / fdiff[i + 1]
        w[i] = np.maximum(0, np.minimum(lower, upper))
    w *= (2.0 / (mel_f[2:n_mels + 2] - mel_f[:n_mels]))[:, None]
    return w


def dft_basis() -> np.ndarray:
    """[2 * (N_FFT//2 + 1), WIN]: windowed cos rows then windowed -sin rows."""
    n = np.arange(WIN)
    k = np.arange(N_FFT // 2 + 1)
    ang = 2 * np.pi * np.outer(k, n) / N_FFT
    w = hann()
    return np.concatenate([np.cos(ang) * w, -np.sin(ang) * w], 0)


def numpy_logmel(wave: np.ndarray) -> np.ndarray:
    """Reference front end in float64: [N] -> [T, 80] log-mel (unstandardised)."""
    wave = np.asarray(wave, np.float64)
    if len(wave) < WIN:
        return np.zeros((0, N_MELS))
    t = (len(wave) - WIN) // HOP + 1
    frames = np.lib.stride_tricks.sliding_window_view(wave, WIN)[::HOP][:t]
    spec = frames @ dft_basis().T
    nb = N_FFT // 2 + 1
    power = spec[:, :nb] ** 2 + spec[:, nb:] ** 2
    return np.log(EPS + power @ mel_filters().T)


def numpy_tokens(wave, mean, std, codebooks) -> np.ndarray:
    x = (numpy_logmel(wave) - mean) / std
    return og.numpy_pq(x, codebooks, SPLITS)[0]


# --- the ONNX graph ------------------------------------------------------------------------

def _front_end(g: og.Graph) -> tuple[str, str]:
    """waveform -> (log-mel [1, T, 80], the token count [1])."""
    n = og.length(g, "waveform")
    x = og.pad_to(g, "waveform", n, WIN)
    x = g.op("Unsqueeze", x, g.i64([1]))                                     # [1, 1, N]
    basis = dft_basis().astype(np.float32)[:, None, :]                       # [514, 1, 400]
    spec = g.op("Conv", x, g.const(basis, "dft_basis"), strides=[HOP], kernel_shape=[WIN],
                pads=[0, 0], hint="spectrum")                                 # [1, 514, T]
    power = g.op("Mul", spec, spec)
    power = g.op("Transpose", power, perm=[0, 2, 1])                         # [1, T, 514]
    fb = mel_filters()
    mel = g.const(np.concatenate([fb, fb], 1).T.astype(np.float32), "mel_filters")  # [514, 80]
    x = g.op("MatMul", power, mel, hint="mel")
    x = g.op("Log", g.op("Add", x, g.const(np.float32(EPS), "eps")), hint="logmel")
    return x, og.token_count(g, n, WIN, HOP)


def build_features():
    """waveform -> `logmel` f32 [1, T, 80] (for fitting)."""
    g = og.Graph()
    x, t = _front_end(g)
    x = og.slice_axis(g, x, 0, t, axis=1)
    g.rename_output(x, "logmel")
    return g.model([og.waveform_input()], [og.features_output("logmel", N_MELS)], "mel_pq_features")


def build_quantizer(mean: np.ndarray, std: np.ndarray, codebooks):
    return og.pq_quantizer_model(_front_end, mean, std, codebooks, SPLITS, "mel_pq",
                                 doc=__doc__ or "")


def _runner(model):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    sess = ort.InferenceSession(model.SerializeToString(), so, providers=["CPUExecutionProvider"])
    name = sess.get_outputs()[0].name
    return lambda w: sess.run([name], {"waveform": np.ascontiguousarray(w, np.float32)})[0]


# --- fitting -------------------------------------------------------------------------------

def fit(audio: apq.AudioSet, out: Path, seed: int = 0, val_fraction: float = 0.1,
        algorithm: str = "minibatch", max_frames: int = 200_000, k: int = K) -> dict:
    train, val = apq.split_tail(audio, val_fraction)
    path, feats, mean, std, books, metrics = apq.fit_quantizer(
        train, val, out, build_features(), build_quantizer, _runner, rf=WIN, hop=HOP,
        splits=SPLITS, k=k, seed=seed, algorithm=algorithm, max_frames=max_frames,
        val_fraction=val_fraction)

    def std_feats(w):
        return (feats(w) - mean) / std

    probe = apq.pick_probe(std_feats, books, SPLITS, SR, seed=seed)
    apq.write_quantizer_card(
        path, name=NAME, kind="mel-pq", groups=[k, k], hop=HOP, rf=WIN, data=audio.data,
        config={"seed": seed, "algorithm": algorithm, "max_frames": max_frames,
                "val_fraction": val_fraction, "window": "hann (periodic)", "win": WIN,
                "n_fft": N_FFT, "n_mels": N_MELS, "fmin": F_MIN, "fmax": F_MAX,
                "mel_scale": "slaney", "mel_norm": "slaney", "log_eps": EPS,
                "groups_dims": [list(s) for s in SPLITS], "features": "logmel80",
                "mean": mean, "std": std},
        metrics=metrics,
        notes="log-mel (25 ms Hann, 10 ms hop, 80 Slaney mels 0-8 kHz, log(1e-6 + x)), "
              "standardised per band with training constants, product-quantized as mel bands "
              f"0-39 and 40-79, {k} k-means centroids each; all in the graph.",
        probe=probe)
    return metrics


def register(sub) -> None:
    p = sub.add_parser("fit-mel-pq", help="fit the mel-pq audio quantizer and export it to ONNX")
    p.add_argument("--wav", nargs="+", metavar="DIR_OR_FILE",
                   help="WAV files or folders (with --tensors: added to its audio)")
    p.add_argument("--tensors", metavar="FILE", help="training-tensors file (its `audio`)")
    add_fit_args(p)
    p.set_defaults(func=run)


def add_fit_args(p: argparse.ArgumentParser, codes: int = K) -> None:
    """The options every `fit-*` command shares; `codes` is its default codes per group."""
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--codes", type=int, default=codes, help=f"codes per group (default {codes})")
    p.add_argument("--val-fraction", type=float, default=0.1,
                   help="tail of every take held out for the metrics (default 0.1)")
    p.add_argument("--algorithm", choices=["minibatch", "full"], default="minibatch",
                   help="sklearn MiniBatchKMeans (default) or KMeans")
    p.add_argument("--max-frames", type=int, default=200_000,
                   help="at most this many training frames for k-means (evenly spaced)")
    p.add_argument("--data-name", default=None,
                   help="name of the corpus for the card (e.g. 'synthetic')")
    p.add_argument("--data-seed", type=int, default=None, help="the corpus seed, for the card")


def load_audio(args) -> apq.AudioSet:
    """--tensors and/or --wav; `--data-name`/`--data-seed` describe the tensors' corpus (or the
    WAV files when alone) in the card."""
    if not args.tensors and not args.wav:
        raise SystemExit("give --tensors FILE and/or --wav DIR_OR_FILE...")
    sets = []
    if args.tensors:
        sets.append(apq.load_tensors(args.tensors))
        if args.data_name:
            sets[0].data[0]["name"] = args.data_name
        if args.data_seed is not None:
            sets[0].data[0]["seed"] = args.data_seed
    if args.wav:
        w = apq.load_wavs(args.wav)
        if not args.tensors and args.data_name:
            w.data[0]["name"] = args.data_name
        if not args.tensors and args.data_seed is not None:
            w.data[0]["seed"] = args.data_seed
        sets.append(w)
    return apq.AudioSet([t for s in sets for t in s.takes], [n for s in sets for n in s.names],
                        [d for s in sets for d in s.data])


def run(args) -> int:
    return run_fit(args, fit, "mel-pq")


def run_fit(args, fit, kind: str) -> int:
    """A `fit-*` command: `fit` on the audio of `args` (see `add_fit_args`), then a summary."""
    s = load_audio(args)
    m = fit(s, Path(args.out), seed=args.seed, val_fraction=args.val_fraction,
            algorithm=args.algorithm, max_frames=args.max_frames, k=args.codes)
    h = m["held_out"]
    print(f"{kind}: {s.minutes:.1f} min of audio; held-out usage/perplexity "
          f"g0 {h['group0']['usage']:.2f}/{h['group0']['perplexity']:.1f}, "
          f"g1 {h['group1']['usage']:.2f}/{h['group1']['perplexity']:.1f} -> {args.out}")
    return 0
