"""Training step of scripts/own_speaker.sh: the VQ-VAE or the phase autoencoder on one speaker.

Calls `qpgesture_models.train_vqvae.train` / `train_phase.train` (what `train-vqvae` and
`train-phase` run) with the configuration overrides a small one-speaker corpus wants, which the
command line does not expose, then scores the result and writes OUT/quality.json:

  vqvae: joint-angle error (degrees) on the held-out part and on the training part, with the
         mean-pose baseline of each, perplexity and codes used;
  phase: validation and last training loss.

Always resumes from OUT/checkpoint.pt when it exists (the checkpoint's configuration wins; only
--epochs still overrides). Run with the models' venv from models/:

  .venv/bin/python ../scripts/own_speaker_train.py vqvae --tensors T --out D [options]

Two small checks for the script as well: `report DIR...` prints one line per DIR/quality.json, and
`check-bvh BVH WAV` checks a generated BVH (frame count against its header, 60 fps, covers the
WAV's duration to within 0.6 s) and exits non-zero when it does not.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["report"]:
        return report([Path(x) for x in argv[1:]])
    if argv[:1] == ["check-bvh"]:
        return check_bvh(*argv[1:3])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("kind", choices=["vqvae", "phase"])
    p.add_argument("--tensors", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--config", default="small")
    p.add_argument("--epochs", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=None, metavar="MIN")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--val-fraction", type=float, default=None,
                   help="held-out share: of each take's tail with one take, of whole takes with several")
    p.add_argument("--crops-per-epoch", type=float, default=None, help="VQ-VAE: crops per epoch / (train frames / crop)")
    p.add_argument("--codebook-size", type=int, default=None, help="VQ-VAE: number of codes")
    p.add_argument("--windows-per-epoch", type=int, default=None, help="phase: windows per epoch")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)

    over = {"val_fraction": a.val_fraction}
    if a.kind == "vqvae":
        from qpgesture_models import train_vqvae as mod
        over.update(crops_per_epoch=a.crops_per_epoch, codebook_size=a.codebook_size)
    else:
        from qpgesture_models import train_phase as mod
        over.update(windows_per_epoch=a.windows_per_epoch)
    over = {k: v for k, v in over.items() if v is not None}
    out = Path(a.out)
    ckpt = out / "checkpoint.pt"
    resume = ckpt.exists()
    if resume and a.epochs is not None:
        # a finished checkpoint makes train() exit with "nothing to do": score it instead
        import torch
        done = torch.load(ckpt, map_location="cpu", weights_only=False)["epoch"]
        if done >= a.epochs:
            print(f"{ckpt} already has {done} of {a.epochs} epochs", file=sys.stderr)
            return score(a.kind, a.tensors, out)
    mod.train(a.tensors, out, config=a.config, epochs=a.epochs, seed=a.seed, resume=resume,
              time_limit=a.time_limit, threads=a.threads, progress=not a.no_progress,
              config_overrides=over)
    return score(a.kind, a.tensors, out)


def score(kind: str, tensors_path: str, out: Path) -> int:
    import torch

    from qpgesture_models import tensors as tz
    from qpgesture_models.training import load_checkpoint

    state = load_checkpoint(out / "checkpoint.pt")
    t = tz.load(tensors_path)
    hist = state["history"]
    q: dict = {"kind": kind, "epochs": state["epoch"], "config": state["config"],
               "train_seconds": round(sum(h["seconds"] for h in hist), 1),
               "split": {k: v for k, v in state["split"].items() if k != "val_takes"}}
    if kind == "vqvae":
        from qpgesture_models.train_vqvae import evaluate
        from qpgesture_models.vqvae import VQVAE, VQVAEConfig

        cfg = VQVAEConfig.from_dict(state["config"])
        sp = tz.split(t, cfg.val_fraction)
        model = VQVAE(cfg)
        model.load_state_dict(state["model"])
        torch.set_num_threads(max(1, torch.get_num_threads()))

        def mean_pose(segs):
            y = np.concatenate([t.frames[s:s + (e - s) // 8 * 8] for s, e in segs])
            return tz.joint_angle_error_deg(np.zeros_like(y), y, t.mean, t.std)

        for name, segs in (("held_out", sp.val), ("train", sp.train)):
            if not segs:
                continue
            m = evaluate(model, t, segs)
            q[name] = {"angle_deg": round(m["val_angle_deg"], 3),
                       "mean_pose_angle_deg": round(mean_pose(segs), 3),
                       "perplexity": round(m["val_perplexity"], 1), "codes_used": m["val_codes_used"],
                       "codebook_size": cfg.codebook_size, "frames": m["val_frames"]}
        best = min(hist, key=lambda h: h.get("val_angle_deg", float("inf")))
        q["best_held_out_epoch"] = {"epoch": best["epoch"], "angle_deg": round(best.get("val_angle_deg", float("nan")), 3)}
        line = (f"VQ-VAE after {q['epochs']} epochs: held-out {q.get('held_out', {}).get('angle_deg')}° "
                f"(mean pose {q.get('held_out', {}).get('mean_pose_angle_deg')}°), training part "
                f"{q['train']['angle_deg']}° (mean pose {q['train']['mean_pose_angle_deg']}°), "
                f"held-out perplexity {q.get('held_out', {}).get('perplexity')}")
    else:
        last = hist[-1]
        q["val_loss"] = round(last["val_loss"], 4)
        q["train_loss"] = round(last["train_loss"], 4)
        q["val_windows"] = last.get("val_windows")
        q["first_epoch_val_loss"] = round(hist[0]["val_loss"], 4)
        line = (f"phase autoencoder after {q['epochs']} epochs: validation loss {q['val_loss']} "
                f"(epoch 1: {q['first_epoch_val_loss']}), training loss {q['train_loss']}")
    (out / "quality.json").write_text(json.dumps(q, indent=1) + "\n")
    print(line, file=sys.stderr)
    return 0


def report(dirs: list[Path]) -> int:
    """One line per OUT/quality.json that exists."""
    for d in dirs:
        f = d / "quality.json"
        if not f.exists():
            continue
        q = json.loads(f.read_text())
        if q["kind"] == "vqvae":
            h, t = q.get("held_out"), q["train"]
            s = (f"VQ-VAE ({q['epochs']} epochs, {q['train_seconds']:.0f} s): "
                 + (f"held-out {h['angle_deg']} deg (mean pose {h['mean_pose_angle_deg']}), " if h else "")
                 + f"training part {t['angle_deg']} deg (mean pose {t['mean_pose_angle_deg']}), "
                 f"codes used {t['codes_used']}/{t['codebook_size']}")
        else:
            s = (f"phase  ({q['epochs']} epochs, {q['train_seconds']:.0f} s): validation loss "
                 f"{q['val_loss']} (after epoch 1: {q['first_epoch_val_loss']}), training loss {q['train_loss']}")
        print(s)
    return 0


def wav_seconds(path: str) -> float:
    """Duration of a RIFF/WAVE file from its header (any PCM or float encoding)."""
    import struct

    with open(path, "rb") as f:
        head = f.read(12)
        if head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            raise SystemExit(f"{path}: not a RIFF/WAVE file")
        rate = align = None
        while True:
            ch = f.read(8)
            if len(ch) < 8:
                raise SystemExit(f"{path}: no data chunk")
            cid, size = ch[:4], struct.unpack("<I", ch[4:])[0]
            if cid == b"fmt ":
                fmt = f.read(size + (size & 1))
                _, _, rate, _, align = struct.unpack("<HHIIH", fmt[:14])
            elif cid == b"data":
                if not rate or not align:
                    raise SystemExit(f"{path}: data before fmt")
                return size / (align * rate)
            else:
                f.seek(size + (size & 1), 1)


def check_bvh(bvh: str, wav: str) -> int:
    """Frame count, rate and span of a generated BVH against its audio; non-zero if it falls short."""
    frames = frame_time = None
    data = 0
    in_motion = False
    with open(bvh) as f:
        for line in f:
            s = line.strip()
            if not in_motion:
                if s.startswith("Frames:"):
                    frames = int(s.split(":")[1])
                elif s.startswith("Frame Time:"):
                    frame_time = float(s.split(":")[1])
                    in_motion = True
            elif s:
                data += 1
    if frames is None or frame_time is None:
        print(f"{bvh}: no MOTION header")
        return 1
    fps = 1.0 / frame_time
    audio = wav_seconds(wav)
    span = data * frame_time
    ok = frames == data and abs(fps - 60.0) < 0.01 and span >= audio - 0.6
    print(f"{bvh}: {data} frames (header {frames}) at {fps:.2f} fps = {span:.2f} s; audio {audio:.2f} s; "
          + ("covers the audio" if ok else "PROBLEM: " + ", ".join(
              x for x, bad in (("header/data frame count differ", frames != data),
                               ("not 60 fps", abs(fps - 60.0) >= 0.01),
                               (f"{audio - span:.2f} s short of the audio", span < audio - 0.6)) if bad)))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
