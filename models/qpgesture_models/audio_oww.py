"""`oww-kmeans`: the speech-embedding front end that the `openwakeword` 0.5.1 wheel ships
(`resources/models/melspectrogram.onnx` and `embedding_model.onnx`, Google's speech_embedding:
96 dims per 80 ms), product-quantized by k-means, composed into one `audio_quantizer` graph
`waveform f32 [1, N] -> tokens i64 [1, T, 2]`.

Inside the graph:
1. `waveform * 32768` (openwakeword feeds int16-valued floats);
2. openwakeword's mel model: a 512-sample DFT as Conv1d at stride 160 without padding, 32 mel
   bands, `10 log10(max(x, 1e-10))`; mel frame `m` covers samples `[160 m, 160 m + 512)`.
   Its last step, clipping at (maximum over the whole input) - 80 dB, is left out: it makes
   every frame depend on all of the input (openwakeword itself applies it per ~0.1 s chunk),
   and it breaks the chunking rule;
3. openwakeword's transform `x / 10 + 2`;
4. windows of 76 mel frames every 8 frames (openwakeword's `_get_embeddings`) through the
   embedding model, batched over the windows: embedding `t` covers mel frames `[8t, 8t + 76)`;
5. standardisation per dimension, then two groups (dims 0-47 and 48-95), 320 k-means centroids
   each.

So hop = 8 * 160 = 1280 samples (12.5 tokens/s) and receptive field = 75 * 160 + 512 = 12512
samples (782 ms): `T = floor((N - 12512) / 1280) + 1`, token `t` from samples
`[1280 t, 1280 t + 12512)` only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import audio_pq as apq
from . import onnx_graph as og
from .audio_melpq import add_fit_args, run_fit

NAME = "oww-kmeans"
SR = 16000
MEL_HOP, MEL_WIN, MEL_BANDS = 160, 512, 32
EMB_WIN, EMB_STEP, EMB_DIM = 76, 8, 96
HOP = EMB_STEP * MEL_HOP                       # 1280
RF = (EMB_WIN - 1) * MEL_HOP + MEL_WIN         # 12512
K = 320
SPLITS = [(0, 48), (48, 96)]
MEL_CLIP_INPUT = "onnx::ReduceMax_31"          # the dB values, before the top-db clip


class OwwMissing(Exception):
    pass


def resources() -> Path:
    try:
        import openwakeword
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise OwwMissing("openwakeword is not installed: "
                         "pip install --no-deps openwakeword==0.5.1") from e
    d = Path(openwakeword.__file__).resolve().parent / "resources" / "models"
    for f in ("melspectrogram.onnx", "embedding_model.onnx"):
        if not (d / f).exists():
            raise OwwMissing(f"{d / f} missing: this openwakeword does not ship its models "
                             "(0.5.1's wheel does)")
    return d


def _models():
    import onnx

    d = resources()
    return onnx.load(str(d / "melspectrogram.onnx")), onnx.load(str(d / "embedding_model.onnx"))


def _cut_mel(mel):
    """openwakeword's mel graph up to the dB values (the global top-db clip removed)."""
    import onnx

    keep, need = [], {MEL_CLIP_INPUT}
    for node in reversed(mel.graph.node):
        if any(o in need for o in node.output):
            keep.append(node)
            need.update(node.input)
    if not any(MEL_CLIP_INPUT in n.output for n in keep):
        raise RuntimeError("unexpected melspectrogram.onnx: no tensor " + MEL_CLIP_INPUT)
    m = onnx.ModelProto()
    m.CopyFrom(mel)
    del m.graph.node[:]
    m.graph.node.extend(reversed(keep))
    used = {i for n in keep for i in n.input}
    inits = [i for i in m.graph.initializer if i.name in used]
    del m.graph.initializer[:]
    m.graph.initializer.extend(inits)
    del m.graph.output[:]
    m.graph.output.extend([onnx.helper.make_tensor_value_info(
        MEL_CLIP_INPUT, onnx.TensorProto.FLOAT, ["batch_size", 1, "time", MEL_BANDS])])
    return m


def _front_end(g: og.Graph) -> tuple[str, str]:
    """waveform -> (embeddings [1, T', 96] on the padded input, the token count T [1])."""
    mel_model, emb_model = _models()
    n = og.length(g, "waveform")
    x = og.pad_to(g, "waveform", n, RF)
    x = g.op("Mul", x, g.const(np.float32(32768.0), "int16_scale"))
    names = g.import_model(_cut_mel(mel_model), "mel/", {"input": x})
    db = names[MEL_CLIP_INPUT]                                              # [1, 1, M, 32]
    spec = g.op("Add", g.op("Div", db, g.const(np.float32(10.0), "ten")),
                g.const(np.float32(2.0), "two"))
    spec = g.op("Reshape", spec, g.i64([-1, MEL_BANDS]))                    # [M, 32]
    m = og.length(g, spec, axis=0)
    tp = g.op("Add", g.op("Div", g.op("Sub", m, g.i64([EMB_WIN])), g.i64([EMB_STEP])), g.i64([1]))
    tp0 = g.op("Squeeze", tp, g.i64([0]))
    starts = g.op("Mul", g.op("Range", g.i64(0), tp0, g.i64(1)), g.i64(EMB_STEP))
    idx = g.op("Add", g.op("Unsqueeze", starts, g.i64([1])),
               g.i64(np.arange(EMB_WIN)[None, :]))                          # [T', 76]
    win = g.op("Gather", spec, idx, axis=0)                                 # [T', 76, 32]
    win = g.op("Unsqueeze", win, g.i64([3]))                                # [T', 76, 32, 1]
    emb_in = emb_model.graph.input[0].name
    names = g.import_model(emb_model, "emb/", {emb_in: win})
    e = names[emb_model.graph.output[0].name]                               # [T', 1, 1, 96]
    e = g.op("Reshape", e, g.i64([1, -1, EMB_DIM]))
    return e, og.token_count(g, n, RF, HOP)


def build_features():
    """waveform -> `embedding` f32 [1, T, 96] (openwakeword's features, for fitting)."""
    g = og.Graph()
    e, t = _front_end(g)
    g.rename_output(og.slice_axis(g, e, 0, t, axis=1), "embedding")
    return g.model([og.waveform_input()], [og.features_output("embedding", EMB_DIM)],
                   "oww_features")


def build_quantizer(mean: np.ndarray, std: np.ndarray, codebooks):
    return og.pq_quantizer_model(_front_end, mean, std, codebooks, SPLITS, "oww_kmeans",
                                 doc=__doc__ or "")


def reference_embeddings(wave: np.ndarray) -> np.ndarray:
    """openwakeword's own pipeline (its two ONNX models, its framing), without the top-db clip:
    [N] float in [-1, 1] -> [T, 96]. For tests."""
    import onnxruntime as ort

    d = resources()
    mel = ort.InferenceSession(_cut_mel(_models()[0]).SerializeToString(),
                               providers=["CPUExecutionProvider"])
    emb = ort.InferenceSession(str(d / "embedding_model.onnx"), providers=["CPUExecutionProvider"])
    x = (np.asarray(wave, np.float32) * 32768.0)[None, :]
    spec = np.squeeze(mel.run([MEL_CLIP_INPUT], {"input": x})[0]) / 10 + 2
    wins = [spec[i:i + EMB_WIN] for i in range(0, spec.shape[0], EMB_STEP)
            if spec[i:i + EMB_WIN].shape[0] == EMB_WIN]
    if not wins:
        return np.zeros((0, EMB_DIM), np.float32)
    batch = np.stack(wins)[..., None].astype(np.float32)
    return emb.run(None, {emb.get_inputs()[0].name: batch})[0].reshape(len(wins), EMB_DIM)


def _runner(model):
    from .audio_melpq import _runner as r

    return r(model)


def fit(audio: apq.AudioSet, out: Path, seed: int = 0, val_fraction: float = 0.1,
        algorithm: str = "minibatch", max_frames: int = 200_000, k: int = K) -> dict:
    train, val = apq.split_tail(audio, val_fraction)
    if not any(len(w) >= RF for w in train) or not any(len(w) >= RF for w in val):
        raise apq.AudioError(f"oww-kmeans needs takes of at least {RF / SR / (1 - val_fraction):.1f}"
                             f" s / {RF / SR / val_fraction:.1f} s for training / held-out frames")
    path, feats, mean, std, books, metrics = apq.fit_quantizer(
        train, val, out, build_features(), build_quantizer, _runner, rf=RF, hop=HOP,
        splits=SPLITS, k=k, seed=seed, algorithm=algorithm, max_frames=max_frames,
        val_fraction=val_fraction)
    probe = apq.pick_probe(lambda w: (feats(w) - mean) / std, books, SPLITS, RF + 7 * HOP,
                           seed=seed, tries=10)
    apq.write_quantizer_card(
        path, name=NAME, kind="oww-kmeans", groups=[k, k], hop=HOP, rf=RF, data=audio.data,
        config={"seed": seed, "algorithm": algorithm, "max_frames": max_frames,
                "val_fraction": val_fraction, "front_end": "openwakeword==0.5.1 "
                "melspectrogram.onnx + embedding_model.onnx (top-db clip removed)",
                "groups_dims": [list(s) for s in SPLITS], "features": "oww-embedding96",
                "mean": mean, "std": std},
        metrics=metrics,
        notes="openwakeword 0.5.1's speech embedding (96 dims / 80 ms), standardised, "
              "product-quantized as dims 0-47 and 48-95, 320 k-means centroids each.",
        probe=probe)
    return metrics


def register(sub) -> None:
    p = sub.add_parser("fit-oww-kmeans",
                       help="fit k-means on openwakeword's speech embedding, export to ONNX")
    p.add_argument("--wav", nargs="+", metavar="DIR_OR_FILE",
                   help="WAV files or folders (with --tensors: added to its audio)")
    p.add_argument("--tensors", metavar="FILE", help="training-tensors file (its `audio`)")
    add_fit_args(p, codes=K)
    p.set_defaults(func=run)


def run(args) -> int:
    return run_fit(args, fit, "oww-kmeans")
