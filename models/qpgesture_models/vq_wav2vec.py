"""`export-vq-wav2vec`: a fairseq vq-wav2vec checkpoint (Gumbel quantizer, 2 groups x 320, as in
the paper) to an `audio_quantizer` ONNX graph, `waveform f32 [1, N] -> tokens i64 [1, T, 2]`.

fairseq is not needed: `vq_wav2vec_fairseq.Wav2VecModel` re-implements fairseq's `models/wav2vec/wav2vec.py`
(ConvFeatureExtractionModel, ConvAggegator, Wav2VecPredictionsModel) and
`modules/gumbel_vector_quantizer.py` with fairseq's module structure and parameter names, so a
checkpoint's `model` state dict loads with `strict=True`. The configuration comes from the
checkpoint's `args` (argparse Namespace or dict, older fairseq) or `cfg["model"]` (newer).

Tokens: for vq-wav2vec the codes come from the quantizer on the feature extractor's output
(the aggregator only consumes them), so a token is `argmax` per group of the quantizer's
`weight_proj` logits on one feature frame (what `GumbelVectorQuantizer.forward_idx` returns in
eval mode). With fairseq's default `conv_feature_layers` the feature frame hop is 160 samples
(100 tokens/s) and its receptive field 465 samples (29 ms).

Chunking: every conv block of fairseq's feature extractor ends in `GroupNorm(1, 512)`, which
normalises over channels *and the whole time axis*: on an utterance every frame depends on all
of it, which no stream can reproduce. The export therefore evaluates the network on one window
per token (`receptive_field` = 465 + 160 * context samples, `--context-frames`, default 0),
batched over the windows, and takes the window's last frame: token `t` depends only on samples
`[160 t, 160 t + receptive_field)`, as docs/FORMATS.md requires. The GroupNorm statistics are
then those of the window, not of the utterance: the tokens are those of fairseq's network run
on that window. `tokens_utterance` (torch) gives fairseq's whole-utterance tokens for
comparison. Cost: about 3x the utterance computation at context 0.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import onnx_graph as og

NAME = "vq-wav2vec"
SR = 16000


def _window_tokens(model):
    """windows [T, W] -> logits of each window's last feature frame [T, groups, num_vars]."""
    import torch

    class WindowTokens(torch.nn.Module):
        def __init__(self, model):
            super().__init__()
            self.fe, self.vq = model.feature_extractor, model.vector_quantizer

        def forward(self, windows):
            f = self.fe(windows)[:, :, -1:]          # [T, C, 1]
            return self.vq.logits(f)[:, 0]          # [T, G, V]

    return WindowTokens(model).eval()


def load_checkpoint(path: str | Path, allow_pickle: bool = False) -> dict:
    import argparse

    import torch

    try:
        with torch.serialization.safe_globals([argparse.Namespace]):
            return torch.load(str(path), map_location="cpu", weights_only=True)
    except Exception as e:
        if not allow_pickle:
            raise RuntimeError(
                f"{path}: could not be read with torch.load(weights_only=True) ({e}). If you "
                "trust the file, pass --allow-pickle to unpickle it in full.") from e
        return torch.load(str(path), map_location="cpu", weights_only=False)


def model_from_checkpoint(ckpt: Mapping[str, Any]):
    from .vq_wav2vec_fairseq import Wav2VecModel, config_from_checkpoint

    m = Wav2VecModel(config_from_checkpoint(ckpt))
    m.load_state_dict(ckpt["model"], strict=True)
    return m.eval()


def window_tokens_torch(model, wave: np.ndarray, context_frames: int = 0):
    """The exported graph's computation in torch: [N] -> (tokens [T, G], logits [T, G, V])."""
    import torch

    hop, rf = model.geometry()
    w = rf + context_frames * hop
    wave = torch.as_tensor(np.asarray(wave, np.float32))
    if len(wave) < w:
        return np.zeros((0, model.cfg["vq_groups"]), np.int64), None
    win = wave.unfold(0, w, hop)
    with torch.no_grad():
        logits = _window_tokens(model)(win)
    return logits.argmax(-1).numpy(), logits.numpy()


def build_graph(model, context_frames: int = 0, work: Path | None = None):
    """The `audio_quantizer` ONNX model (see the module doc), its hop and receptive field."""
    import tempfile
    import warnings

    import onnx
    import torch

    hop, rf = model.geometry()
    win = rf + context_frames * hop
    core = _window_tokens(model)
    with tempfile.TemporaryDirectory(dir=work) as tmp:
        p = Path(tmp) / "core.onnx"
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # TorchScript-exporter deprecation and tracer notes
            torch.onnx.export(core, (torch.zeros(3, win),), str(p), dynamo=False,
                              opset_version=og.OPSET, input_names=["windows"],
                              output_names=["logits"],
                              dynamic_axes={"windows": {0: "T"}, "logits": {0: "T"}})
        core_model = onnx.load(str(p))
    g = og.Graph()
    n = og.length(g, "waveform")
    x = og.pad_to(g, "waveform", n, win)
    x = g.op("Squeeze", x, g.i64([0]))                                       # [N']
    npad = og.length(g, x, axis=0)
    tp = g.op("Add", g.op("Div", g.op("Sub", npad, g.i64([win])), g.i64([hop])), g.i64([1]))
    starts = g.op("Mul", g.op("Range", g.i64(0), g.op("Squeeze", tp, g.i64([0])), g.i64(1)),
                  g.i64(hop))
    idx = g.op("Add", g.op("Unsqueeze", starts, g.i64([1])), g.i64(np.arange(win)[None, :]))
    windows = g.op("Gather", x, idx, axis=0)                                 # [T', W]
    names = g.import_model(core_model, "vq/", {"windows": windows})
    tok = g.op("ArgMax", names["logits"], axis=2, keepdims=0)               # [T', G]
    tok = g.op("Unsqueeze", tok, g.i64([0]))                                 # [1, T', G]
    t = og.token_count(g, n, win, hop)
    g.rename_output(og.slice_axis(g, tok, 0, t, axis=1), "tokens")
    groups = model.cfg["vq_groups"]
    return g.model([og.waveform_input()], [og.tokens_output(groups)], "vq_wav2vec",
                   doc=__doc__ or ""), hop, win


def export(checkpoint: str | Path, out: Path, context_frames: int = 0,
           allow_pickle: bool = False) -> Path:
    import onnx

    from . import audio_pq as apq
    from . import cards

    ckpt = load_checkpoint(checkpoint, allow_pickle)
    model = model_from_checkpoint(ckpt)
    out.mkdir(parents=True, exist_ok=True)
    m, hop, win = build_graph(model, context_frames, work=out)
    path = out / "audio_quantizer.onnx"
    onnx.save_model(m, str(path))
    v, g = model.cfg["vq_vars"], model.cfg["vq_groups"]
    rng = np.random.default_rng(0)
    probe = (0.05 * rng.standard_normal(win + 9 * hop)).astype(np.float32)
    return apq.write_quantizer_card(
        path, name=NAME, kind="vq-wav2vec", groups=[v] * g, hop=hop, rf=win,
        data=[{"name": f"fairseq checkpoint {Path(checkpoint).name}",
               "sha256": cards.sha256_file(checkpoint)}],
        config={"context_frames": context_frames, "fairseq_config": {
            k: model.cfg[k] for k in ("conv_feature_layers", "activation", "vq_type", "vq_vars",
                                      "vq_groups", "vq_depth", "combine_groups",
                                      "log_compression", "skip_connections_feat")}},
        metrics={}, probe=probe,
        notes="Pretrained fairseq vq-wav2vec, not trained here. Tokens = argmax per group of the "
              "Gumbel quantizer's logits on the feature extractor's last frame of a window of "
              f"{win} samples per token (GroupNorm statistics per window; see vq_wav2vec.py).")


def make_fake_checkpoint(path: str | Path, cfg: Mapping[str, Any] | None = None, seed: int = 0,
                         namespace: bool = True):
    """A randomly initialised network saved like a fairseq checkpoint (for tests)."""
    import argparse

    import torch

    from .vq_wav2vec_fairseq import VQ_WAV2VEC_GUMBEL, Wav2VecModel

    torch.manual_seed(seed)
    full = dict(VQ_WAV2VEC_GUMBEL, **(cfg or {}))
    model = Wav2VecModel(full).eval()
    args = dict(full, arch="wav2vec", vq_temp="(2,0.5,0.999995)", offset="auto")
    torch.save({"args": argparse.Namespace(**args) if namespace else args,
                "model": model.state_dict(), "optimizer_history": [], "extra_state": {}},
               str(path))
    return model


def register(sub) -> None:
    p = sub.add_parser("export-vq-wav2vec",
                       help="export a fairseq vq-wav2vec checkpoint as an audio quantizer")
    p.add_argument("--checkpoint", required=True, help="fairseq vq-wav2vec .pt file")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--context-frames", type=int, default=0,
                   help="extra feature frames of context per token window (default 0: the "
                        "465-sample receptive field)")
    p.add_argument("--allow-pickle", action="store_true",
                   help="fully unpickle a checkpoint that weights_only loading rejects")
    p.set_defaults(func=run)


def run(args) -> int:
    card = export(args.checkpoint, Path(args.out), args.context_frames, args.allow_pickle)
    print(f"vq-wav2vec -> {card}")
    return 0
