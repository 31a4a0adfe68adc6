"""`qpgesture-models export-vqvae` and `export-phase`: ONNX graphs with their cards.

    qpgesture-models export-vqvae --checkpoint runs/vqvae/checkpoint.pt --out models/default
        -> vqvae_encoder.onnx/.json, vqvae_decoder.onnx/.json
    qpgesture-models export-phase --checkpoint runs/phase/checkpoint.pt --out models/default
        -> phase_encoder.onnx/.json

Exporter: torch's TorchScript-based ("legacy") ONNX exporter, `dynamo=False`, opset 17, so that
export works offline without onnxscript; the time axis (and the phase encoder's batch axis) are
dynamic. After export each graph is run by ONNX Runtime against torch on a second, longer
input (the export fails if they differ), and the card's probe is recorded (cards.write_card).

Probes never hold corpus frames: the VQ-VAE probe motion is the decoder's output for seeded
random codes, chosen (among seeds) so that every code's nearest-codebook margin is clear of
float noise (the probe's integer codes must reproduce exactly on any CPU); the phase probe is a
seeded sum of sinusoids scaled by the network's own input mean and std.
"""

from __future__ import annotations

import hashlib
import io
import sys
import warnings
from pathlib import Path

import numpy as np

from . import cards

OPSET = 17
VERSION = "0.1.0"


def add_export_command(sub, name: str, help: str, func, version: str = VERSION) -> None:
    """An `export-*` command: a checkpoint in, ONNX models and their cards out."""
    p = sub.add_parser(name, help=help)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--version", default=version)
    p.add_argument("--notes", default="", help="free text for the card's training.notes")
    p.set_defaults(func=func)


def register(sub) -> None:
    add_export_command(sub, "export-vqvae",
                       "export the VQ-VAE encoder and decoder to ONNX with cards", run_vqvae)
    add_export_command(sub, "export-phase", "export the phase encoder to ONNX with its card",
                       run_phase)


def export_onnx(module, args: tuple, path: Path, input_names, output_names, dynamic_axes) -> Path:
    import onnx
    import torch

    module.eval()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        buf = io.BytesIO()
        torch.onnx.export(module, args, buf, dynamo=False, opset_version=OPSET,
                          input_names=list(input_names), output_names=list(output_names),
                          dynamic_axes=dynamic_axes, do_constant_folding=True)
    model = onnx.load_from_string(buf.getvalue())
    model.producer_name = "qpgesture-models"
    onnx.checker.check_model(model)
    path.write_bytes(model.SerializeToString())
    return path


def _compare_ort(path: Path, feeds: dict, torch_outs: dict, atol=1e-4, rtol=1e-3) -> None:
    outs = cards.run_onnx(path, feeds)
    for k, want in torch_outs.items():
        try:
            cards.compare(k, outs[k], want, atol, rtol)
        except cards.CardError as e:
            raise cards.CardError(f"{path.name}: ONNX Runtime differs from torch: {e}") from None


# ---------------------------------------------------------------- VQ-VAE

def _load_model(checkpoint, kind: str, label: str, build):
    """(model in eval mode, checkpoint dict) of a `kind` checkpoint (a path or the dict itself);
    `build(config_dict)` makes the untrained model."""
    from .training import load_checkpoint

    st = load_checkpoint(checkpoint) if not isinstance(checkpoint, dict) else checkpoint
    if st.get("kind") != kind:
        raise SystemExit(f"{checkpoint} is not a {label} checkpoint")
    m = build(st["config"])
    m.load_state_dict(st["model"])
    m.eval()
    return m, st


def load_vqvae(checkpoint):
    from .vqvae import VQVAE, VQVAEConfig

    return _load_model(checkpoint, "vqvae", "VQ-VAE", lambda c: VQVAE(VQVAEConfig.from_dict(c)))


def _probe_codes(model, n_codes: int = 8, tries: int = 64):
    """Seeded random codes whose decoded motion re-encodes with clear nearest-code margins."""
    import torch

    best = None
    for seed in range(tries):
        g = torch.Generator().manual_seed(1000 + seed)
        codes = torch.randint(0, model.config.codebook_size, (1, n_codes), generator=g)
        with torch.no_grad():
            motion = model.decode(codes)
            z = model.encoder(motion.transpose(1, 2)).permute(0, 2, 1).reshape(-1, model.config.code_dim)
            d = model.quantizer.distances(z)
            two = d.topk(2, dim=1, largest=False).values
            gap = float(((two[:, 1] - two[:, 0]) / (two[:, 0].abs() + 1e-6)).min())
        if best is None or gap > best[0]:
            best = (gap, codes, motion)
        if gap > 1e-3:
            break
    return best


def export_vqvae(checkpoint, out, version: str = VERSION, notes: str = "") -> list[Path]:
    import torch

    from .vqvae import DecoderExport, EncoderExport

    m, st = load_vqvae(checkpoint)
    cfg = m.config
    out = Path(out)
    ds = m.downsample
    cb = m.quantizer.codebook.detach().numpy().astype(np.float32)
    params = {"frame_dim": cfg.frame_dim, "downsample": ds, "codebook_size": cfg.codebook_size,
              "code_dim": cfg.code_dim, "fps": int(st.get("fps", 60)),
              "mean": np.asarray(st["mean"], np.float32), "std": np.asarray(st["std"], np.float32),
              "context_codes": m.context_codes(),
              "codebook_sha256": hashlib.sha256(cb.tobytes()).hexdigest()}
    metrics = _vq_metrics(st)
    training = cards.training_section(
        data=[st["tensors"]], config={**cfg.to_dict(), "seed": st["seed"], "epochs_done": st["epoch"]},
        metrics={**metrics, "split": st.get("split", {})},
        notes=notes or f"gesture VQ-VAE ({cfg.name} configuration) trained with qpgesture-models train-vqvae")
    gap, codes, motion = _probe_codes(m)
    if gap <= 1e-4:
        print(f"warning: probe codes' nearest-code margin is only {gap:.2e}", file=sys.stderr)

    enc_path = export_onnx(EncoderExport(m), (motion,), out / "vqvae_encoder.onnx", ["motion"], ["codes"],
                           {"motion": {1: "T"}, "codes": {1: "T/8"}})
    dec_path = export_onnx(DecoderExport(m), (codes,), out / "vqvae_decoder.onnx", ["codes"], ["motion"],
                           {"codes": {1: "K"}, "motion": {1: "8K"}})
    # second, longer input: ORT must agree with torch
    g = torch.Generator().manual_seed(7)
    long_codes = torch.randint(0, cfg.codebook_size, (1, 21), generator=g)
    with torch.no_grad():
        long_motion = m.decode(long_codes)
        want_dec = long_motion.numpy()
        want_enc = m.encode(long_motion).numpy()
    _compare_ort(dec_path, {"codes": long_codes.numpy()}, {"motion": want_dec})
    got_enc = cards.run_onnx(enc_path, {"motion": want_dec})["codes"]
    mismatch = float((got_enc != want_enc).mean())
    if mismatch > 0.05:
        raise cards.CardError(f"vqvae_encoder.onnx: {mismatch:.0%} of codes differ from torch")

    enc_card = cards.write_card(
        enc_path, name=f"gesture-vqvae-{cfg.name}-encoder", role="vqvae_encoder", version=version,
        inputs=[cards.spec("motion", "float32", [1, "T", cfg.frame_dim])],
        outputs=[cards.spec("codes", "int64", [1, "T/8"])],
        params=params, training=training, probe_inputs={"motion": motion.numpy()})
    dec_card = cards.write_card(
        dec_path, name=f"gesture-vqvae-{cfg.name}-decoder", role="vqvae_decoder", version=version,
        inputs=[cards.spec("codes", "int64", [1, "K"])],
        outputs=[cards.spec("motion", "float32", [1, "8K", cfg.frame_dim])],
        params=params, training=training, probe_inputs={"codes": codes.numpy()})
    return [enc_path, enc_card, dec_path, dec_card]


def _vq_metrics(st) -> dict:
    h = st.get("history") or []
    if not h:
        return {"note": "untrained"}
    last = h[-1]
    keys = ("val_angle_deg", "val_l1", "val_perplexity", "val_codes_used", "train_loss", "train_rec",
            "train_perplexity", "train_codes_used")
    m = {k: last[k] for k in keys if k in last}
    m.update(st.get("baseline", {}))
    m["epochs"] = last["epoch"]
    m["train_seconds"] = round(sum(x["seconds"] for x in h), 1)
    return m


# ---------------------------------------------------------------- phase

def load_phase(checkpoint):
    from .phase import PhaseAutoencoder, PhaseConfig

    return _load_model(checkpoint, "phase", "phase",
                       lambda c: PhaseAutoencoder(PhaseConfig.from_dict(c)))


def phase_probe(model, batch: int = 1, seed: int = 11) -> np.ndarray:
    c = model.config
    rng = np.random.default_rng(seed)
    t = np.arange(c.window)[:, None] / c.fps
    f = rng.uniform(0.5, 3.0, size=(batch, 1, c.input_dim))
    ph = rng.uniform(0, 2 * np.pi, size=(batch, 1, c.input_dim))
    x = np.sin(2 * np.pi * f * t[None] + ph)
    x = x * model.in_std.numpy() + model.in_mean.numpy()
    return x.astype(np.float32)


PHASE_OUTPUTS = ("manifold", "amplitude", "frequency", "offset", "shift")


def _phase_probe_clear(model, tries: int = 32) -> np.ndarray:
    """A probe whose phase shifts keep clear of atan2's ±0.5 turn branch cut."""
    import torch

    best = None
    for k in range(tries):
        x = phase_probe(model, 1, seed=11 + k)
        with torch.no_grad():
            s = model.encode(torch.from_numpy(x))[4]
        margin = float((0.5 - s.abs()).min())
        if best is None or margin > best[0]:
            best = (margin, x)
        if margin > 1e-3:
            break
    return best[1]


def export_phase(checkpoint, out, version: str = VERSION, notes: str = "") -> list[Path]:
    import torch

    from .phase import PhaseEncoderExport

    m, st = load_phase(checkpoint)
    c = m.config
    out = Path(out)
    probe = _phase_probe_clear(m)
    path = export_onnx(PhaseEncoderExport(m), (torch.from_numpy(probe),), out / "phase_encoder.onnx",
                       ["velocity"], list(PHASE_OUTPUTS),
                       {"velocity": {0: "B"}, **{k: {0: "B"} for k in PHASE_OUTPUTS}})
    x3 = phase_probe(m, 3, seed=12)
    with torch.no_grad():
        want = dict(zip(PHASE_OUTPUTS, (o.numpy() for o in m.encode(torch.from_numpy(x3)))))
    _compare_ort(path, {"velocity": x3}, want)
    h = st.get("history") or []
    metrics = {"val_loss": h[-1]["val_loss"], "train_loss": h[-1]["train_loss"], "epochs": h[-1]["epoch"],
               "val_windows": h[-1]["val_windows"],
               "val_amplitude_mean": h[-1].get("val_amplitude_mean"),
               "val_frequency_mean_hz": h[-1].get("val_frequency_mean_hz"),
               "train_seconds": round(sum(x["seconds"] for x in h), 1)} if h else {"note": "untrained"}
    card = cards.write_card(
        path, name=f"phase-autoencoder-{c.name}", role="phase_encoder", version=version,
        inputs=[cards.spec("velocity", "float32", ["B", c.window, c.input_dim])],
        outputs=[cards.spec("manifold", "float32", ["B", 2 * c.channels])]
        + [cards.spec(k, "float32", ["B", c.channels]) for k in PHASE_OUTPUTS[1:]],
        params={"window": c.window, "channels": c.channels, "fps": c.fps, "input_dim": c.input_dim,
                "velocity_mean": m.in_mean.numpy(), "velocity_std": m.in_std.numpy()},
        training=cards.training_section(
            data=[st["tensors"]], config={**c.to_dict(), "seed": st["seed"], "epochs_done": st["epoch"]},
            metrics={**metrics, "split": st.get("split", {})},
            notes=notes or f"phase autoencoder ({c.name} configuration) trained with qpgesture-models train-phase"),
        probe_inputs={"velocity": probe})
    return [path, card]


def run_vqvae(args) -> int:
    for p in export_vqvae(args.checkpoint, args.out, args.version, args.notes):
        print(p)
    return 0


def run_phase(args) -> int:
    for p in export_phase(args.checkpoint, args.out, args.version, args.notes):
        print(p)
    return 0
