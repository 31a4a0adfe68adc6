"""all-MiniLM-L6-v2 as an ONNX graph written from its safetensors with `onnx.helper`: no PyTorch.

The same contract as the `torch.onnx` export (`text_encoder.py`):

    input_ids, attention_mask, token_type_ids  i64 [B, L]  ->  sentence_embedding  f32 [B, 384]

and the same operations in the same order as that export, so that ONNX Runtime runs the same
kernels on the same numbers: BERT embeddings (word + token type, then + position) and their
LayerNorm; per layer, Q/K/V as `MatMul` by the transposed weight then `Add` of the bias, heads
split by `Reshape` + `Transpose`, scores scaled by one `Mul` by 1/sqrt(head size), the padding
mask added as 0 or the lowest float32, `Softmax`, the output projection, residual and LayerNorm,
the feed-forward block with exact (erf) GELU, residual and LayerNorm; then mean pooling over
`attention_mask` (sum / clamp(count, 1e-9)) and L2 normalisation (`ReduceL2`, clamp 1e-12).

Only the architecture hyper-parameters are read from the model's `config.json` (hidden size,
heads, layers, LayerNorm epsilon, exact GELU); anything else there (another activation, relative
positions) is refused rather than exported wrongly.

Needs `onnx`, `safetensors` and numpy.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

from .onnx_graph import Graph

OPSET = 17
INPUTS = ("input_ids", "attention_mask", "token_type_ids")
OUTPUT = "sentence_embedding"


@dataclass(frozen=True)
class BertConfig:
    hidden: int
    heads: int
    layers: int
    intermediate: int
    eps: float

    @property
    def head_size(self) -> int:
        return self.hidden // self.heads


def read_config(path: Path) -> BertConfig:
    """The hyper-parameters of a BERT `config.json`; ValueError for what this graph cannot do."""
    c = json.loads(Path(path).read_text(encoding="utf-8"))
    if c.get("model_type") != "bert":
        raise ValueError(f"{path}: model_type {c.get('model_type')!r}, expected 'bert'")
    if c.get("hidden_act") != "gelu":
        raise ValueError(f"{path}: hidden_act {c.get('hidden_act')!r}, only exact 'gelu' is written")
    if c.get("position_embedding_type", "absolute") != "absolute":
        raise ValueError(f"{path}: position_embedding_type {c['position_embedding_type']!r}, "
                         "only 'absolute' is written")
    cfg = BertConfig(hidden=int(c["hidden_size"]), heads=int(c["num_attention_heads"]),
                     layers=int(c["num_hidden_layers"]), intermediate=int(c["intermediate_size"]),
                     eps=float(c["layer_norm_eps"]))
    if cfg.hidden % cfg.heads:
        raise ValueError(f"{path}: hidden_size {cfg.hidden} is not a multiple of "
                         f"num_attention_heads {cfg.heads}")
    return cfg


def load_weights(path: Path) -> dict[str, np.ndarray]:
    """The float32 tensors of `model.safetensors`, keys without a leading `bert.`."""
    from safetensors.numpy import load_file

    w = load_file(str(path))
    return {k.removeprefix("bert."): v for k, v in w.items()}


class _Bert:
    """Writes the encoder into a `Graph`, one method per block."""

    def __init__(self, g: Graph, w: dict[str, np.ndarray], cfg: BertConfig):
        self.g, self.w, self.cfg = g, w, cfg

    def weight(self, key: str, transpose: bool = False) -> str:
        if key not in self.w:
            raise ValueError(f"model.safetensors has no tensor {key!r}")
        a = np.asarray(self.w[key], np.float32)
        if transpose:
            a = np.ascontiguousarray(a.T)
        return self.g.const(a, key + (".T" if transpose else ""))

    def f32(self, value: float, hint: str) -> str:
        return self.g.const(np.asarray(value, np.float32), hint)

    def linear(self, x: str, prefix: str) -> str:
        y = self.g.op("MatMul", x, self.weight(prefix + ".weight", transpose=True))
        return self.g.op("Add", self.weight(prefix + ".bias"), y)

    def layer_norm(self, x: str, prefix: str) -> str:
        return self.g.op("LayerNormalization", x, self.weight(prefix + ".weight"),
                         self.weight(prefix + ".bias"), axis=-1, epsilon=self.cfg.eps)

    def embeddings(self) -> str:
        g = self.g
        length = g.op("Gather", g.op("Shape", "input_ids"), g.i64(1), axis=0)
        positions = g.op("Range", g.i64(0), length, g.i64(1))
        words = g.op("Gather", self.weight("embeddings.word_embeddings.weight"), "input_ids")
        types = g.op("Gather", self.weight("embeddings.token_type_embeddings.weight"),
                     "token_type_ids")
        pos = g.op("Gather", self.weight("embeddings.position_embeddings.weight"),
                   g.op("Unsqueeze", positions, g.i64([0])))
        x = g.op("Add", g.op("Add", words, types), pos)
        return self.layer_norm(x, "embeddings.LayerNorm")

    def additive_mask(self) -> str:
        """[B, 1, 1, L]: 0 where attention_mask is set, the lowest float32 where it is not."""
        g = self.g
        keep = g.op("Cast", g.op("Unsqueeze", "attention_mask", g.i64([1, 2])),
                    to=TensorProto.BOOL)
        lowest = float(np.finfo(np.float32).min)
        return g.op("Where", keep, self.f32(0.0, "zero"), self.f32(lowest, "lowest"))

    def heads(self, x: str, perm: list[int]) -> str:
        shape = self.g.i64([0, 0, self.cfg.heads, self.cfg.head_size])
        return self.g.op("Transpose", self.g.op("Reshape", x, shape), perm=perm)

    def attention(self, x: str, mask: str, p: str) -> str:
        g = self.g
        q = self.heads(self.linear(x, p + ".attention.self.query"), [0, 2, 1, 3])
        k = self.heads(self.linear(x, p + ".attention.self.key"), [0, 2, 3, 1])
        v = self.heads(self.linear(x, p + ".attention.self.value"), [0, 2, 1, 3])
        scale = self.f32(1.0 / np.sqrt(self.cfg.head_size), "scale")
        scores = g.op("Add", g.op("Mul", g.op("MatMul", q, k), scale), mask)
        ctx = g.op("MatMul", g.op("Softmax", scores, axis=-1), v)
        ctx = g.op("Reshape", g.op("Transpose", ctx, perm=[0, 2, 1, 3]),
                   g.i64([0, 0, self.cfg.hidden]))
        y = g.op("Add", self.linear(ctx, p + ".attention.output.dense"), x)
        return self.layer_norm(y, p + ".attention.output.LayerNorm")

    def gelu(self, x: str) -> str:
        g = self.g
        e = g.op("Erf", g.op("Div", x, self.f32(np.sqrt(2.0), "sqrt2")))
        return g.op("Mul", g.op("Mul", x, g.op("Add", e, self.f32(1.0, "one"))),
                    self.f32(0.5, "half"))

    def feed_forward(self, x: str, p: str) -> str:
        h = self.gelu(self.linear(x, p + ".intermediate.dense"))
        y = self.g.op("Add", self.linear(h, p + ".output.dense"), x)
        return self.layer_norm(y, p + ".output.LayerNorm")

    def pooled(self, x: str) -> str:
        """Mean over the attended tokens, then L2-normalised."""
        g = self.g
        m = g.op("Cast", g.op("Unsqueeze", "attention_mask", g.i64([-1])), to=TensorProto.FLOAT)
        axis = g.i64([1])
        total = g.op("ReduceSum", g.op("Mul", x, m), axis, keepdims=0)
        count = g.op("Clip", g.op("ReduceSum", m, axis, keepdims=0), self.f32(1e-9, "eps_count"))
        mean = g.op("Div", total, count)
        norm = g.op("Clip", g.op("ReduceL2", mean, axes=[1], keepdims=1),
                    self.f32(1e-12, "eps_norm"))
        return g.op("Div", mean, norm)


def build(weights: dict[str, np.ndarray], cfg: BertConfig, name: str = "all-minilm-l6-v2",
          doc: str = "") -> onnx.ModelProto:
    """The sentence-embedding graph of a BERT encoder from its weights (keys without `bert.`)."""
    g = Graph()
    bert = _Bert(g, weights, cfg)
    x = bert.embeddings()
    mask = bert.additive_mask()
    for i in range(cfg.layers):
        p = f"encoder.layer.{i}"
        x = bert.feed_forward(bert.attention(x, mask, p), p)
    g.rename_output(bert.pooled(x), OUTPUT)
    inputs = [helper.make_tensor_value_info(n, TensorProto.INT64, ["B", "L"]) for n in INPUTS]
    outputs = [helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, ["B", cfg.hidden])]
    return g.model(inputs, outputs, name, doc=doc, opset=OPSET)


def export_onnx(model_dir: Path, path: Path) -> BertConfig:
    """Write the graph of the sentence-transformers model in `model_dir` to `path`."""
    model_dir = Path(model_dir)
    cfg = read_config(model_dir / "config.json")
    pooling = model_dir / "1_Pooling" / "config.json"
    if pooling.exists():
        pc = json.loads(pooling.read_text(encoding="utf-8"))
        if not pc.get("pooling_mode_mean_tokens") or any(
                pc.get(k) for k in ("pooling_mode_cls_token", "pooling_mode_max_tokens",
                                    "pooling_mode_mean_sqrt_len_tokens")):
            raise ValueError(f"{pooling}: only mean pooling is written")
    m = build(load_weights(model_dir / "model.safetensors"), cfg,
              doc="all-MiniLM-L6-v2 sentence embeddings (mean pooled, L2-normalised), written "
                  "from model.safetensors by qpgesture_models.text_graph")
    onnx.save_model(m, str(path))
    return cfg
