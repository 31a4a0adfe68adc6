"""Model cards (docs/FORMATS.md, "Model cards"): write, read and check them.

Shared by every exporter in this package. The usual flow is::

    from qpgesture_models import cards
    torch.onnx.export(..., "out/vqvae_encoder.onnx", ...)
    cards.write_card(
        "out/vqvae_encoder.onnx",
        name="gesture-vqvae-encoder", role="vqvae_encoder", version="0.1.0",
        inputs=[cards.spec("motion", "float32", [1, "T", 135])],
        outputs=[cards.spec("codes", "int64", [1, "K"])],
        params={...}, training=cards.training_section(data=[...], config={...}, metrics={...}),
        probe_inputs={"motion": np.zeros((1, 64, 135), np.float32)},
    )

`write_card` runs ONNX Runtime on the probe input, stores input and output in the card
(flat row-major `data` lists beside `dtype` and `shape`), the sha256 of the `.onnx` file and the
file name, and writes `NAME.json` beside `NAME.onnx`. `check_card` re-runs the probe and compares
(integers exactly, floats within `atol + rtol*|expected|`), the same rule the Rust
`qpgesture models check` applies.

Importing this module does not import torch.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

CARD_VERSION = 1
DTYPES = {"float32": np.float32, "int64": np.int64}
ROLES = ("audio_quantizer", "text_encoder", "vqvae_encoder", "vqvae_decoder", "phase_encoder",
         "motion_encoder")

Shape = Sequence["int | str"]


class CardError(Exception):
    """A card that does not follow FORMATS.md, or a probe that does not reproduce."""


def sha256_file(path: str | Path, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            b = f.read(chunk)
            if not b:
                break
            h.update(b)
    return h.hexdigest()


def spec(name: str, dtype: str, shape: Shape) -> dict:
    """One `inputs`/`outputs` entry: integers for fixed axes, strings for dynamic ones."""
    if dtype not in DTYPES:
        raise CardError(f"dtype {dtype!r} is not one of {sorted(DTYPES)}")
    for d in shape:
        if not (isinstance(d, str) or (isinstance(d, int) and not isinstance(d, bool) and d >= 0)):
            raise CardError(f"shape axis {d!r} of {name!r} must be a non-negative int or a string")
    return {"name": name, "dtype": dtype, "shape": list(shape)}


def _dtype_name(a: np.ndarray) -> str:
    if a.dtype == np.float32:
        return "float32"
    if a.dtype == np.int64:
        return "int64"
    raise CardError(f"probe arrays must be float32 or int64, got {a.dtype}")


def array_entry(a: np.ndarray) -> dict:
    """`{"dtype", "shape", "data"}` with `data` the flat row-major values."""
    a = np.ascontiguousarray(a)
    name = _dtype_name(a)
    if name == "float32":
        if not np.isfinite(a).all():
            raise CardError("probe holds a non-finite float")
        # shortest decimal that reads back as the same float32 (numpy's float32 str)
        vals = [float(str(v)) for v in a.reshape(-1)]
    else:
        vals = [int(v) for v in a.reshape(-1)]
    return {"dtype": name, "shape": [int(d) for d in a.shape], "data": vals}


def entry_array(e: Mapping[str, Any]) -> np.ndarray:
    """Inverse of `array_entry`."""
    dt = DTYPES.get(e.get("dtype"))
    if dt is None:
        raise CardError(f"probe dtype {e.get('dtype')!r} is not one of {sorted(DTYPES)}")
    shape = tuple(int(d) for d in e["shape"])
    data = np.asarray(e["data"], dtype=np.float64 if dt == np.float32 else np.int64)
    if data.size != int(np.prod(shape, dtype=np.int64)):
        raise CardError(f"probe data has {data.size} values, shape {list(shape)} needs {int(np.prod(shape))}")
    return data.astype(dt).reshape(shape)


def session(onnx_path: str | Path):
    """A deterministic single-threaded CPU ONNX Runtime session."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.log_severity_level = 3
    return ort.InferenceSession(str(onnx_path), sess_options=so, providers=["CPUExecutionProvider"])


def run_onnx(onnx_path: str | Path, inputs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Run the model once; returns every output by name."""
    sess = session(onnx_path)
    names = [o.name for o in sess.get_outputs()]
    outs = sess.run(names, {k: np.ascontiguousarray(v) for k, v in inputs.items()})
    return dict(zip(names, outs))


def _check_specs(sess_io, specs: Sequence[dict], what: str) -> None:
    got = {x.name: x for x in sess_io}
    want = [s["name"] for s in specs]
    if sorted(got) != sorted(want):
        raise CardError(f"card {what} {want} differ from the ONNX graph's {sorted(got)}")
    type_of = {"float32": "tensor(float)", "int64": "tensor(int64)"}
    for s in specs:
        g = got[s["name"]]
        if g.type != type_of[s["dtype"]]:
            raise CardError(f"{what} {s['name']!r}: card says {s['dtype']}, graph has {g.type}")
        if len(g.shape) != len(s["shape"]):
            raise CardError(f"{what} {s['name']!r}: card rank {len(s['shape'])}, graph rank {len(g.shape)}")
        for i, (cd, gd) in enumerate(zip(s["shape"], g.shape)):
            if isinstance(cd, int) and isinstance(gd, int) and cd != gd:
                raise CardError(f"{what} {s['name']!r} axis {i}: card {cd}, graph {gd}")
            if isinstance(cd, str) and isinstance(gd, int):
                raise CardError(f"{what} {s['name']!r} axis {i}: card says dynamic {cd!r}, graph fixes {gd}")


def training_section(
    data: Sequence[Mapping[str, Any]] = (),
    config: Mapping[str, Any] | None = None,
    metrics: Mapping[str, Any] | None = None,
    notes: str = "",
) -> dict:
    """The card's `training` object. `data` entries: `{"name", "seed"?, "minutes"?, "sha256", ...}`."""
    return {"data": [dict(d) for d in data], "config": dict(config or {}),
            "metrics": dict(metrics or {}), "notes": notes}


def write_card(
    onnx_path: str | Path,
    *,
    name: str,
    role: str,
    version: str,
    inputs: Sequence[dict],
    outputs: Sequence[dict],
    params: Mapping[str, Any],
    training: Mapping[str, Any],
    probe_inputs: Mapping[str, np.ndarray],
    atol: float = 1e-4,
    rtol: float = 1e-3,
    card_path: str | Path | None = None,
) -> Path:
    """Run the probe through ONNX Runtime and write the card beside the model. Returns its path."""
    onnx_path = Path(onnx_path)
    if role not in ROLES:
        raise CardError(f"role {role!r} is not one of {ROLES}")
    sess = session(onnx_path)
    _check_specs(sess.get_inputs(), inputs, "inputs")
    _check_specs(sess.get_outputs(), outputs, "outputs")
    if sorted(probe_inputs) != sorted(s["name"] for s in inputs):
        raise CardError(f"probe inputs {sorted(probe_inputs)} differ from the inputs {[s['name'] for s in inputs]}")
    feeds = {k: np.ascontiguousarray(v) for k, v in probe_inputs.items()}
    for s in inputs:
        if _dtype_name(feeds[s["name"]]) != s["dtype"]:
            raise CardError(f"probe input {s['name']!r} is {feeds[s['name']].dtype}, card says {s['dtype']}")
    out_names = [s["name"] for s in outputs]
    outs = dict(zip(out_names, sess.run(out_names, feeds)))
    card = {
        "card_version": CARD_VERSION,
        "name": name,
        "role": role,
        "version": version,
        "file": onnx_path.name,
        "sha256": sha256_file(onnx_path),
        "inputs": [dict(s) for s in inputs],
        "outputs": [dict(s) for s in outputs],
        "params": _jsonable(dict(params)),
        "training": _jsonable(dict(training)),
        "probe": {
            "inputs": {k: array_entry(feeds[k]) for k in (s["name"] for s in inputs)},
            "outputs": {k: array_entry(outs[k]) for k in out_names},
            "atol": float(atol),
            "rtol": float(rtol),
        },
    }
    path = Path(card_path) if card_path is not None else onnx_path.with_suffix(".json")
    path.write_text(dumps(card))
    return path


def dumps(obj: Any) -> str:
    """Indented JSON with every list of scalars on one line (shapes, probe data, mean, std)."""
    lists: list[list] = []

    def walk(x):
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items()}
        if isinstance(x, list):
            if x and all(v is None or isinstance(v, (int, float, str, bool)) for v in x):
                lists.append(x)
                return f"@@list{len(lists) - 1}@@"
            return [walk(v) for v in x]
        return x

    text = json.dumps(walk(obj), indent=1)
    for i, x in enumerate(lists):
        text = text.replace(f'"@@list{i}@@"', json.dumps(x, separators=(",", ":")), 1)
    return text + "\n"


def read_card(path: str | Path) -> dict:
    card = json.loads(Path(path).read_text())
    for k in ("card_version", "name", "role", "version", "file", "sha256", "inputs", "outputs",
              "params", "training", "probe"):
        if k not in card:
            raise CardError(f"{path}: card has no {k!r}")
    if card["card_version"] != CARD_VERSION:
        raise CardError(f"{path}: card_version {card['card_version']}, expected {CARD_VERSION}")
    return card


def compare(name: str, got: np.ndarray, want: np.ndarray, atol: float, rtol: float) -> None:
    """Raise CardError unless `got` matches `want` by the card rule."""
    if tuple(got.shape) != tuple(want.shape):
        raise CardError(f"output {name!r}: shape {list(got.shape)}, probe has {list(want.shape)}")
    if want.dtype == np.int64:
        bad = np.flatnonzero(got.reshape(-1) != want.reshape(-1))
        if bad.size:
            i = int(bad[0])
            raise CardError(f"output {name!r}: {bad.size} integers differ (first at {i}: "
                            f"{got.reshape(-1)[i]} vs {want.reshape(-1)[i]})")
    else:
        g = got.astype(np.float64).reshape(-1)
        w = want.astype(np.float64).reshape(-1)
        err = np.abs(g - w) - (atol + rtol * np.abs(w))
        if (err > 0).any() or not np.isfinite(g).all():
            i = int(np.nanargmax(err))
            raise CardError(f"output {name!r}: max excess {float(np.nanmax(err)):.3g} at {i} "
                            f"({g[i]} vs {w[i]}, atol {atol}, rtol {rtol})")


def check_card(card_path: str | Path, onnx_path: str | Path | None = None) -> dict:
    """Verify the hash and re-run the probe. Returns the card; raises CardError on any mismatch."""
    card_path = Path(card_path)
    card = read_card(card_path)
    onnx_path = Path(onnx_path) if onnx_path is not None else card_path.parent / card["file"]
    digest = sha256_file(onnx_path)
    if digest != card["sha256"]:
        raise CardError(f"{onnx_path}: sha256 {digest} differs from the card's {card['sha256']}")
    probe = card["probe"]
    feeds = {k: entry_array(v) for k, v in probe["inputs"].items()}
    outs = run_onnx(onnx_path, feeds)
    for k, e in probe["outputs"].items():
        if k not in outs:
            raise CardError(f"probe output {k!r} is not an output of {onnx_path.name}")
        compare(k, outs[k], entry_array(e), float(probe["atol"]), float(probe["rtol"]))
    return card


def _jsonable(x: Any) -> Any:
    """numpy scalars/arrays and Paths to plain JSON values (for params, config, metrics)."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        if x.dtype == np.float32:  # shortest decimals that read back as the same float32
            flat = np.empty(x.size, dtype=object)
            flat[:] = [float(str(v)) for v in x.reshape(-1)]
            return flat.reshape(x.shape).tolist()
        return _jsonable(x.tolist())
    if isinstance(x, np.float32):
        return float(str(x))
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, float) and not math.isfinite(x):
        raise CardError("card values must be finite")
    return x
