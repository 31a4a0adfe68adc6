"""The evaluation plots of docs/EVALUATION.md, as PNG (matplotlib, Agg backend).

    qpgesture-models plot-speed-hist --hist COND.plots/speed_hist.json --out speed.png [--joints A,B]
    qpgesture-models plot-phase-pca --tensors corpus.safetensors --out phase_pca.png \
        [--model models/default/phase_encoder.onnx] [--color both|time|frequency] [--stride 10]
    qpgesture-models plot-codes --codes T.codes.json --words T.json --out codes.png \
        [--start 0] [--seconds 12]

Inputs:
- speed histograms: JSON with, per joint, `bin_width` (speed units per bin, e.g. cm/s), and the
  `natural` and `generated` probability arrays (bin k covers [k, k+1) x bin_width), either as
  `{"joints": {NAME: {...}}}`, `{"joints": [{"joint": NAME, ...}]}` or `{NAME: {...}}`; a
  top-level `bin_width` is the default for joints without one, and a joint's `hellinger`, when
  present, goes into its panel title;
- phase manifold: the training tensors of `qpgesture corpus export` (docs/FORMATS.md) run through
  the phase encoder ONNX (raw rotational velocity in, normalisation inside), 240-frame windows every
  `--stride` frames of each original (non-mirrored) take; the 16-d manifold's first two principal
  components, coloured by seconds into the take and by the amplitude-weighted mean frequency;
- code timeline: the codes JSON of `qpgesture generate --codes` (per step `first_frame`, `time`,
  `codes`, `winner`) and a words file (JSON, TSV or TextGrid, as the corpus reads them).

Importing this module does not import matplotlib, torch or onnxruntime.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

SILENCE = {"", "sil", "sp", "spn", "<unk>", "<sil>", "<sp>", "[noise]", "<noise>"}
WINNER_COLOURS = {"audio": "#1f77b4", "audio_second": "#9ecae1", "text": "#d62728",
                  "text_second": "#fc9272", "pose": "#2ca02c", "pose_second": "#a1d99b",
                  "random": "#7f7f7f"}


class PlotInputError(ValueError):
    pass


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    _pyplot().close(fig)
    return out


# ---------------------------------------------------------------- (a) speed histograms

def load_speed_hist(path) -> dict[str, dict]:
    """{joint: {"bin_width", "natural", "generated", "hellinger"?}} in file order (module doc)."""
    d = json.loads(Path(path).read_text())
    if not isinstance(d, dict):
        raise PlotInputError(f"{path}: expected a JSON object")
    # `qpgesture eval --plots` names it `bin_width_cm_s`.
    default_bw = d.get("bin_width", d.get("bin_width_cm_s"))
    joints = d.get("joints", d)
    if isinstance(joints, list):
        items = [(str(j.get("joint", j.get("name", i))), j) for i, j in enumerate(joints)]
    elif isinstance(joints, dict):
        items = [(k, v) for k, v in joints.items() if isinstance(v, dict)]
    else:
        raise PlotInputError(f"{path}: `joints` must be an object or a list")
    out = {}
    for name, j in items:
        if "natural" not in j or "generated" not in j:
            continue
        bw = j.get("bin_width", default_bw)
        if bw is None or not float(bw) > 0:
            raise PlotInputError(f"{path}: joint {name!r} has no positive bin_width")
        nat = np.asarray(j["natural"], dtype=np.float64)
        gen = np.asarray(j["generated"], dtype=np.float64)
        if nat.ndim != 1 or gen.ndim != 1:
            raise PlotInputError(f"{path}: joint {name!r}: natural/generated must be flat arrays")
        rec = {"bin_width": float(bw), "natural": nat, "generated": gen}
        if "hellinger" in j:
            rec["hellinger"] = float(j["hellinger"])
        out[name] = rec
    if not out:
        raise PlotInputError(f"{path}: no joint with `natural` and `generated` histograms")
    return out


def plot_speed_hist(hist: dict[str, dict], out, joints: list[str] | None = None, title: str = "",
                    units: str = "cm/s") -> Path:
    plt = _pyplot()
    names = joints or list(hist)
    missing = [n for n in names if n not in hist]
    if missing:
        raise PlotInputError(f"no histogram for joints {missing} (have {list(hist)})")
    cols = min(5, len(names))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.3 * rows + 0.5), squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax, name in zip(axes.flat, names):
        h = hist[name]
        bw = h["bin_width"]
        for key, colour in (("natural", "0.25"), ("generated", "C3")):
            p = h[key]
            edges = np.arange(p.size + 1) * bw
            ax.stairs(p, edges, color=colour, lw=1.2, label=key)
        t = name if "hellinger" not in h else f"{name}  (H = {h['hellinger']:.3f})"
        ax.set_title(t, fontsize=8)
        ax.tick_params(labelsize=7)
        n = max(h["natural"].size, h["generated"].size)
        ax.set_xlim(0, n * bw)
        # Log scale: the tails (fast strokes, jolts at joins) are where the two differ.
        positive = [v for key in ("natural", "generated") for v in h[key] if v > 0]
        if positive:
            ax.set_yscale("log")
            ax.set_ylim(min(positive) * 0.5, max(positive) * 2.0)
    axes.flat[0].legend(fontsize=7, frameon=False)
    fig.supxlabel(f"joint speed ({units})", fontsize=8)
    fig.supylabel("probability per bin (log scale)", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


# ---------------------------------------------------------------- (b) phase manifold PCA

def phase_windows(velocity: np.ndarray, take_frames: np.ndarray, takes: list[dict], window: int,
                  stride: int, mirrored: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(window starts, take index, frame of the window centre within its take) over the original
    takes (and the mirrored ones with `mirrored`)."""
    starts, take_idx, centre = [], [], []
    for i in range(len(take_frames) - 1):
        if not mirrored and takes[i].get("mirrored", False):
            continue
        s, e = int(take_frames[i]), int(take_frames[i + 1])
        st = np.arange(s, e - window + 1, stride, dtype=np.int64)
        starts.append(st)
        take_idx.append(np.full(st.size, i))
        centre.append(st - s + window // 2)
    if not starts or sum(x.size for x in starts) == 0:
        raise PlotInputError(f"no take holds a {window}-frame window")
    return np.concatenate(starts), np.concatenate(take_idx), np.concatenate(centre)


def run_phase_encoder(model_path, velocity: np.ndarray, starts: np.ndarray, window: int,
                      batch: int = 128) -> dict[str, np.ndarray]:
    from . import cards

    sess = cards.session(model_path)
    names = [o.name for o in sess.get_outputs()]
    outs = {n: [] for n in names}
    idx = np.arange(window)[None, :]
    for b in range(0, starts.size, batch):
        x = np.ascontiguousarray(velocity[starts[b:b + batch, None] + idx], dtype=np.float32)
        for n, o in zip(names, sess.run(names, {"velocity": x})):
            outs[n].append(o)
    return {n: np.concatenate(v) for n, v in outs.items()}


def pca2(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N x 2 projection on the first two principal components, their explained variance ratios)."""
    xc = x - x.mean(0)
    _, s, vt = np.linalg.svd(xc, full_matrices=False)
    var = s ** 2
    ratio = var[:2] / var.sum() if var.sum() > 0 else np.zeros(2)
    return xc @ vt[:2].T, ratio


def plot_phase_pca(manifold: np.ndarray, seconds: np.ndarray, frequency: np.ndarray, out,
                   color: str = "both", title: str = "") -> Path:
    """`manifold` [N, 16]; `seconds` [N] into the take; `frequency` [N] Hz."""
    plt = _pyplot()
    if color not in ("both", "time", "frequency"):
        raise PlotInputError(f"--color {color!r}: one of both, time, frequency")
    xy, ratio = pca2(np.asarray(manifold, np.float64))
    panels = [("time", seconds, "seconds into the take", "viridis"),
              ("frequency", frequency, "amplitude-weighted mean frequency (Hz)", "plasma")]
    panels = [p for p in panels if color in ("both", p[0])]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (_, c, label, cmap) in zip(axes[0], panels):
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=c, s=3, cmap=cmap, alpha=0.7, linewidths=0)
        cb = fig.colorbar(sc, ax=ax)
        cb.set_label(label, fontsize=8)
        ax.set_xlabel(f"PC 1 ({100 * ratio[0]:.0f}% of variance)", fontsize=8)
        ax.set_ylabel(f"PC 2 ({100 * ratio[1]:.0f}%)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(title or f"phase manifold, first two principal components ({len(xy)} windows)",
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def phase_pca_from_tensors(tensors_path, out, model_path, stride: int = 10, color: str = "both",
                           mirrored: bool = False) -> Path:
    from . import cards
    from . import tensors as tz

    card = cards.read_card(Path(model_path).with_suffix(".json"))
    window = int(card["params"]["window"])
    t = tz.load(tensors_path)
    if int(card["params"].get("fps", t.fps)) != t.fps:
        raise PlotInputError(f"{tensors_path} is {t.fps} fps, the phase encoder expects "
                             f"{card['params']['fps']}")
    starts, _, centre = phase_windows(t.velocity, t.take_frames, t.takes, window, stride, mirrored)
    o = run_phase_encoder(model_path, t.velocity, starts, window)
    amp, freq = o["amplitude"], o["frequency"]
    f_mean = (amp * freq).sum(1) / np.maximum(amp.sum(1), 1e-9)
    n_takes = len(set(np.searchsorted(t.take_frames, starts, side="right").tolist()))
    return plot_phase_pca(o["manifold"], centre / t.fps, f_mean, out, color,
                          title=f"phase manifold of {Path(tensors_path).name}: PCA of {starts.size} "
                                f"windows ({window} frames, every {stride}) of {n_takes} takes")


# ---------------------------------------------------------------- (c) code timeline

def read_words(path) -> list[tuple[float, float, str]]:
    """(start, end, word) from a JSON, TSV/CSV or TextGrid words file; silence labels dropped."""
    path = Path(path)
    text = path.read_text(encoding="utf-8-sig")
    if path.suffix.lower() == ".textgrid" or text.lstrip().startswith("File type"):
        words = _textgrid_words(text, path)
    elif text.lstrip()[:1] in ("[", "{"):
        d = json.loads(text)
        items = d["words"] if isinstance(d, dict) else d
        words = [(float(w["start"]), float(w["end"]), str(w.get("word", w.get("text", ""))))
                 for w in items]
    else:
        words = _tsv_words(text, path)
    return [w for w in words if w[2].strip().lower() not in SILENCE]


def _tsv_words(text: str, path) -> list[tuple[float, float, str]]:
    out, seen = [], False
    sep = "\t" if "\t" in text else ","
    for line in text.splitlines():
        if not line.strip():
            continue
        f = line.rstrip("\r").split(sep, 2)
        try:
            s, e = float(f[0]), float(f[1])
        except (ValueError, IndexError):
            if not seen:
                seen = True
                continue  # a header
            raise PlotInputError(f"{path}: expected start{sep!r}end{sep!r}word, found {line!r}") from None
        seen = True
        word = f[2].split("\t")[0].strip() if len(f) > 2 else ""
        out.append((s, e, word))
    return out


_TG_TOKEN = re.compile(r'"((?:[^"]|"")*)"|(<exists>|<absent>)|(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)|\[[^\]]*\]|!.*')


def _textgrid_words(text: str, path) -> list[tuple[float, float, str]]:
    """Long or short text TextGrid as one value stream (labels and `[n]` skipped, as Praat)."""
    vals = []
    for m in _TG_TOKEN.finditer(text):
        if m.group(1) is not None:
            vals.append(m.group(1).replace('""', '"'))
        elif m.group(2) is not None:
            vals.append(m.group(2) == "<exists>")
        elif m.group(3) is not None:
            vals.append(float(m.group(3)))
    try:
        # "ooTextFile" "TextGrid" xmin xmax <exists> n_tiers
        i = 2 + 2
        if not isinstance(vals[i], bool):
            raise PlotInputError(f"{path}: not a TextGrid with tiers")
        n_tiers = int(vals[i + 1])
        i += 2
        tiers = []
        for _ in range(n_tiers):
            cls, name, n = vals[i], vals[i + 1], int(vals[i + 4])
            i += 5
            if cls == "IntervalTier":
                tiers.append((str(name), [(float(vals[i + 3 * k]), float(vals[i + 3 * k + 1]),
                                           str(vals[i + 3 * k + 2])) for k in range(n)]))
                i += 3 * n
            else:  # TextTier: time, mark
                i += 2 * n
    except (IndexError, TypeError, ValueError) as e:
        raise PlotInputError(f"{path}: unreadable TextGrid ({e})") from None
    if not tiers:
        raise PlotInputError(f"{path}: no interval tier")
    for name, ws in tiers:
        if name.lower() == "words":
            return ws
    return tiers[0][1]


def code_blocks(codes_json: dict) -> list[dict]:
    """Per code `{start, end, code, step, winner}` in seconds, from the codes JSON: a step's codes
    follow each other from its `first_frame`, each `frames per step / codes per step` frames long
    (the step spacing of `first_frame`; 8 frames when there is one step)."""
    steps = codes_json.get("steps")
    if not steps:
        raise PlotInputError("codes JSON has no steps")
    fps = float(codes_json.get("fps", 60.0))
    ff = [int(s["first_frame"]) for s in steps]
    n = len(steps[0]["codes"])
    per_step = int(np.median(np.diff(ff))) if len(ff) > 1 else 8 * n
    code_frames = per_step / max(n, 1)
    out = []
    for s in steps:
        for k, c in enumerate(s["codes"]):
            a = (s["first_frame"] + k * code_frames) / fps
            out.append({"start": a, "end": a + code_frames / fps, "code": int(c),
                        "step": int(s.get("index", 0)), "winner": s.get("winner", "")})
    return out


def plot_codes(codes_json: dict, words: list[tuple[float, float, str]], out, start: float = 0.0,
               seconds: float = 12.0, title: str = "") -> Path:
    plt = _pyplot()
    from matplotlib.patches import Patch, Rectangle

    blocks = code_blocks(codes_json)
    end = start + seconds
    blocks = [b for b in blocks if b["end"] > start and b["start"] < end]
    if not blocks:
        raise PlotInputError(f"no code between {start} s and {end} s")
    cmap = plt.get_cmap("tab20")
    fig, ax = plt.subplots(figsize=(max(8.0, seconds * 1.1), 3.4))
    steps_seen = {}
    for b in blocks:
        ax.add_patch(Rectangle((b["start"], 1.0), b["end"] - b["start"], 1.0,
                               facecolor=cmap(b["code"] % 20), edgecolor="white", lw=0.5))
        if b["end"] - b["start"] > 0.09:
            ax.text((b["start"] + b["end"]) / 2, 1.5, str(b["code"]), ha="center", va="center",
                    fontsize=6, rotation=90)
        st = steps_seen.setdefault(b["step"], [b["start"], b["end"], b["winner"]])
        st[1] = max(st[1], b["end"])
    for a, e, w in steps_seen.values():
        ax.add_patch(Rectangle((a, 2.1), e - a, 0.35, facecolor=WINNER_COLOURS.get(w, "black"),
                               edgecolor="white", lw=0.8))
    for ws, we, w in words:
        if we <= start or ws >= end:
            continue
        ax.plot([ws, we], [0.85, 0.85], color="0.5", lw=1.5, solid_capstyle="butt")
        ax.text((ws + we) / 2, 0.75, w, ha="center", va="top", fontsize=7, rotation=45)
    ax.set_xlim(start, end)
    ax.set_ylim(-0.2, 2.6)
    ax.set_yticks([0.5, 1.5, 2.27], ["words", "codes", "winner"], fontsize=8)
    ax.set_xlabel("seconds", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    used = sorted({w for _, _, w in steps_seen.values()})
    ax.legend(handles=[Patch(facecolor=WINNER_COLOURS.get(w, "black"), label=w) for w in used],
              loc="upper right", bbox_to_anchor=(1.0, 1.18), ncol=len(used), fontsize=7, frameon=False)
    ax.set_title(title or "codes per step (colour: code id mod 20), the winning modality and the words",
                 fontsize=9, loc="left")
    fig.tight_layout()
    return _save(fig, out)


# ---------------------------------------------------------------- CLI

def register(sub) -> None:
    p = sub.add_parser("plot-speed-hist", help="speed histograms natural vs generated (PNG)")
    p.add_argument("--hist", required=True, help="JSON: per joint bin_width, natural, generated")
    p.add_argument("--out", required=True)
    p.add_argument("--joints", default="", help="comma-separated joints (default: all in the file)")
    p.add_argument("--title", default="")
    p.set_defaults(func=run_speed)
    p = sub.add_parser("plot-phase-pca", help="the phase manifold's first two principal components (PNG)")
    p.add_argument("--tensors", required=True, help="training tensors (qpgesture corpus export)")
    p.add_argument("--out", required=True)
    p.add_argument("--model", default=str(Path(__file__).resolve().parents[1] / "default" / "phase_encoder.onnx"))
    p.add_argument("--stride", type=int, default=10, help="frames between windows")
    p.add_argument("--color", default="both", choices=["both", "time", "frequency"])
    p.add_argument("--mirrored", action="store_true", help="include the mirrored takes")
    p.set_defaults(func=run_phase_pca)
    p = sub.add_parser("plot-codes", help="a code timeline under the words (PNG)")
    p.add_argument("--codes", required=True, help="codes JSON of qpgesture generate --codes")
    p.add_argument("--words", default=None, help="words file (JSON, TSV or TextGrid)")
    p.add_argument("--out", required=True)
    p.add_argument("--start", type=float, default=0.0)
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--title", default="")
    p.set_defaults(func=run_codes)


def run_speed(args) -> int:
    joints = [j.strip() for j in args.joints.split(",") if j.strip()] or None
    print(plot_speed_hist(load_speed_hist(args.hist), args.out, joints, args.title))
    return 0


def run_phase_pca(args) -> int:
    print(phase_pca_from_tensors(args.tensors, args.out, args.model, args.stride, args.color,
                                 args.mirrored))
    return 0


def run_codes(args) -> int:
    codes = json.loads(Path(args.codes).read_text())
    words = read_words(args.words) if args.words else []
    print(plot_codes(codes, words, args.out, args.start, args.seconds, args.title))
    return 0
