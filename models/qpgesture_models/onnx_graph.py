"""Small helpers to write ONNX graphs by hand (shared by the `mel-pq` and `oww-kmeans` audio
quantizers).

All graphs here use opset 13 semantics (Unsqueeze/Split/ReduceSum axes as inputs, Pad with
`pads` as an input) so that imported opset-13 models (openwakeword's) compose unchanged.

The audio-quantizer token rule (docs/FORMATS.md): `T = floor((N - rf) / hop) + 1` tokens for
`N >= rf`, none below; token `t` depends only on samples `[t*hop, t*hop + rf)`. The graphs
realise the "none below" part by zero-padding the input at the end up to `rf` samples (so that
convolutions never see an input shorter than their kernel) and slicing the tokens to `T`
computed from the unpadded length; for `N >= rf` the padding is empty.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 13


class Graph:
    """Collects nodes and initializers; `op` returns the output name(s)."""

    def __init__(self):
        self.nodes: list[onnx.NodeProto] = []
        self.inits: list[onnx.TensorProto] = []
        self._n = 0
        self._names: set[str] = set()

    def fresh(self, hint: str) -> str:
        self._n += 1
        name = f"{hint}_{self._n}"
        while name in self._names:
            self._n += 1
            name = f"{hint}_{self._n}"
        self._names.add(name)
        return name

    def const(self, value, hint: str = "c", dtype=None) -> str:
        a = np.asarray(value, dtype=dtype)
        if a.dtype == np.float64:
            a = a.astype(np.float32)
        name = self.fresh(hint)
        self.inits.append(numpy_helper.from_array(a, name))
        return name

    def i64(self, values, hint: str = "i") -> str:
        return self.const(np.asarray(values, dtype=np.int64), hint)

    def op(self, op_type: str, *inputs: str, n_out: int = 1, hint: str | None = None, **attrs):
        outs = [self.fresh(hint or op_type.lower()) for _ in range(n_out)]
        self.nodes.append(helper.make_node(op_type, list(inputs), outs,
                                           name=self.fresh("n_" + op_type), **attrs))
        return outs[0] if n_out == 1 else outs

    def rename_output(self, tensor: str, name: str) -> str:
        """Make `tensor` available under the graph-output `name` (an Identity node)."""
        self.nodes.append(helper.make_node("Identity", [tensor], [name], name=self.fresh("n_out")))
        return name

    def import_model(self, model: onnx.ModelProto, prefix: str, inputs: dict[str, str]) -> dict:
        """Copy `model`'s nodes and initializers in under `prefix`, feeding its graph inputs from
        `inputs` (its input name -> a tensor of this graph). Returns its tensor names mapped
        (original name -> name here) for every value it produces."""
        g = model.graph
        init_names = {i.name for i in g.initializer}
        mapping = dict(inputs)

        def m(name: str) -> str:
            if name == "":
                return ""
            if name not in mapping:
                mapping[name] = prefix + name
                self._names.add(mapping[name])
            return mapping[name]

        for init in g.initializer:
            t = onnx.TensorProto()
            t.CopyFrom(init)
            t.name = m(init.name)
            self.inits.append(t)
        for node in g.node:
            n = onnx.NodeProto()
            n.CopyFrom(node)
            del n.input[:]
            n.input.extend(m(x) for x in node.input)
            del n.output[:]
            n.output.extend(m(x) for x in node.output)
            n.name = prefix + (node.name or node.op_type)
            self.nodes.append(n)
        missing = [i.name for i in g.input if i.name not in init_names and i.name not in inputs]
        if missing:
            raise ValueError(f"inputs {missing} of the imported model are not fed")
        return mapping

    def model(self, inputs: Sequence[onnx.ValueInfoProto], outputs: Sequence[onnx.ValueInfoProto],
              name: str, doc: str = "", opset: int = OPSET) -> onnx.ModelProto:
        graph = helper.make_graph(self.nodes, name, list(inputs), list(outputs),
                                  initializer=self.inits, doc_string=doc)
        m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)],
                              producer_name="qpgesture-models")
        m.ir_version = 8  # readable by every ONNX Runtime >= 1.10
        onnx.checker.check_model(m, full_check=True)
        return m


def waveform_input() -> onnx.ValueInfoProto:
    return helper.make_tensor_value_info("waveform", TensorProto.FLOAT, [1, "N"])


def tokens_output(groups: int) -> onnx.ValueInfoProto:
    return helper.make_tensor_value_info("tokens", TensorProto.INT64, [1, "T", groups])


def features_output(name: str, dim: int) -> onnx.ValueInfoProto:
    return helper.make_tensor_value_info(name, TensorProto.FLOAT, [1, "T", dim])


def length(g: Graph, x: str, axis: int = 1) -> str:
    """The size of `x` along `axis`, as an int64 tensor of shape [1]."""
    shape = g.op("Shape", x)
    return g.op("Gather", shape, g.i64([axis]), axis=0)


def token_count(g: Graph, n: str, rf: int, hop: int) -> str:
    """`T = max(N - rf + hop, 0) // hop` ([1] int64): `floor((N - rf)/hop) + 1`, 0 below rf."""
    t = g.op("Max", g.op("Add", n, g.i64([hop - rf])), g.i64([0]))
    return g.op("Div", t, g.i64([hop]))


def pad_to(g: Graph, wave: str, n: str, rf: int) -> str:
    """Zero-pad `wave` [1, N] at the end to at least `rf` samples."""
    extra = g.op("Max", g.op("Sub", g.i64([rf]), n), g.i64([0]))
    pads = g.op("Concat", g.i64([0, 0, 0]), extra, axis=0)
    return g.op("Pad", wave, pads, mode="constant")


def slice_axis(g: Graph, x: str, start: str | int, end: str, axis: int) -> str:
    s = g.i64([start]) if isinstance(start, int) else start
    return g.op("Slice", x, s, end, g.i64([axis]))


def standardize(g: Graph, x: str, mean: np.ndarray, std: np.ndarray) -> str:
    """(x - mean) / std over the last axis, as a subtraction and a multiplication."""
    x = g.op("Sub", x, g.const(np.asarray(mean, np.float32), "mean"))
    return g.op("Mul", x, g.const((1.0 / np.asarray(std, np.float64)).astype(np.float32), "inv_std"))


def pq_argmin(g: Graph, x: str, codebooks: Sequence[np.ndarray],
              splits: Sequence[tuple[int, int]]) -> str:
    """Product quantization: `x` [1, T, D] -> int64 [1, T, G]. Group `j` takes dims
    `splits[j] = (a, b)` and picks the nearest of `codebooks[j]` [K_j, b - a] in squared
    Euclidean distance, computed as `|c|^2 - 2 x.c` (the `|x|^2` term does not change the
    argmin); ties go to the lowest index."""
    outs = []
    for j, (cb, (a, b)) in enumerate(zip(codebooks, splits)):
        cb = np.asarray(cb, np.float32)
        xs = g.op("Slice", x, g.i64([a]), g.i64([b]), g.i64([2]), hint=f"group{j}")
        dots = g.op("MatMul", xs, g.const((-2.0 * cb.T).astype(np.float32), f"codebook{j}_m2t"))
        sq = (cb.astype(np.float64) ** 2).sum(1).astype(np.float32)
        d = g.op("Add", dots, g.const(sq, f"codebook{j}_sq"), hint=f"dist{j}")
        outs.append(g.op("ArgMin", d, axis=2, keepdims=1, hint=f"tok{j}"))
    return outs[0] if len(outs) == 1 else g.op("Concat", *outs, axis=2)


def pq_quantizer_model(front_end, mean: np.ndarray, std: np.ndarray,
                       codebooks: Sequence[np.ndarray], splits: Sequence[tuple[int, int]],
                       name: str, doc: str = "") -> onnx.ModelProto:
    """The `audio_quantizer` graph shared by mel-pq and oww-kmeans: `front_end(g) -> (x, t)`
    gives the features [1, T', D] and the token count `t`; they are standardised,
    product-quantized and cut to `t` tokens."""
    g = Graph()
    x, t = front_end(g)
    tok = pq_argmin(g, standardize(g, x, mean, std), codebooks, splits)
    g.rename_output(slice_axis(g, tok, 0, t, axis=1), "tokens")
    return g.model([waveform_input()], [tokens_output(len(splits))], name, doc=doc)


def numpy_pq(x: np.ndarray, codebooks: Sequence[np.ndarray],
             splits: Sequence[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Reference of `pq_argmin` in float64 on x [T, D]: tokens [T, G] and the squared distance
    of every code [T, G, K] (for checks that allow for float32 near-ties)."""
    toks, dists = [], []
    for cb, (a, b) in zip(codebooks, splits):
        xs = x[:, a:b].astype(np.float64)
        c = np.asarray(cb, np.float64)
        d = (xs ** 2).sum(1)[:, None] - 2 * xs @ c.T + (c ** 2).sum(1)[None, :]
        toks.append(d.argmin(1))
        dists.append(d)
    return np.stack(toks, 1).astype(np.int64), np.stack(dists, 1)
