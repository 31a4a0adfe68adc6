"""scripts/own_speaker.sh and its helper scripts/own_speaker_train.py.

The helper's BVH and WAV checks are tested on small files written here. The script itself is
run in its --smoke mode (tiny networks, one epoch each) on the BEAT take of ../shared/data, or,
where that is absent, on a one-minute synthetic speaker; it is skipped where the release binary,
the text encoder or (for the synthetic corpus) espeak-ng is missing.
"""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from script_loader import load_script

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "own_speaker.sh"
BIN = REPO / "target" / "release" / "qpgesture"
BEAT = REPO.parent / "shared" / "data" / "beat"


def helper():
    return load_script("own_speaker_train")


def write_wav(path: Path, seconds: float, rate: int = 16000, float32: bool = True, extra_chunk: bool = True):
    n = int(round(seconds * rate))
    if float32:
        fmt_tag, bits, data = 3, 32, np.zeros(n, "<f4").tobytes()
    else:
        fmt_tag, bits, data = 1, 16, np.zeros(n, "<i2").tobytes()
    align = bits // 8
    fmt = struct.pack("<HHIIHH", fmt_tag, 1, rate, rate * align, align, bits)
    chunks = b"fmt " + struct.pack("<I", len(fmt)) + fmt
    if extra_chunk:  # a LIST chunk of odd size (padded) before the data
        chunks += b"LIST" + struct.pack("<I", 3) + b"abc\0"
    chunks += b"data" + struct.pack("<I", len(data)) + data
    path.write_bytes(b"RIFF" + struct.pack("<I", 4 + len(chunks)) + b"WAVE" + chunks)


def write_bvh(path: Path, frames: int, frame_time: float, header_frames: int | None = None):
    head = ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n"
            "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\n")
    body = "".join("0 0 0\n" for _ in range(frames))
    path.write_text(head + f"Frames: {header_frames if header_frames is not None else frames}\n"
                    f"Frame Time: {frame_time:.6f}\n" + body)


def test_wav_seconds_reads_float_and_int_headers(tmp_path):
    h = helper()
    write_wav(tmp_path / "f.wav", 1.5)
    write_wav(tmp_path / "i.wav", 2.25, rate=22050, float32=False, extra_chunk=False)
    assert h.wav_seconds(str(tmp_path / "f.wav")) == pytest.approx(1.5)
    assert h.wav_seconds(str(tmp_path / "i.wav")) == pytest.approx(2.25, abs=1e-4)


def test_check_bvh(tmp_path, capsys):
    h = helper()
    write_wav(tmp_path / "a.wav", 2.0)
    write_bvh(tmp_path / "ok.bvh", 120, 1 / 60)
    assert h.check_bvh(str(tmp_path / "ok.bvh"), str(tmp_path / "a.wav")) == 0
    assert "covers the audio" in capsys.readouterr().out
    write_bvh(tmp_path / "slow.bvh", 60, 1 / 30)
    assert h.check_bvh(str(tmp_path / "slow.bvh"), str(tmp_path / "a.wav")) == 1
    assert "not 60 fps" in capsys.readouterr().out
    write_bvh(tmp_path / "short.bvh", 60, 1 / 60)
    assert h.check_bvh(str(tmp_path / "short.bvh"), str(tmp_path / "a.wav")) == 1
    assert "short of the audio" in capsys.readouterr().out
    write_bvh(tmp_path / "lies.bvh", 120, 1 / 60, header_frames=100)
    assert h.check_bvh(str(tmp_path / "lies.bvh"), str(tmp_path / "a.wav")) == 1


def test_help_and_bad_arguments():
    r = subprocess.run(["bash", str(SCRIPT), "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "TAKES_DIR OUT_DIR" in r.stdout
    r = subprocess.run(["bash", str(SCRIPT), "/nonexistent-takes", "/tmp/x"], capture_output=True, text=True)
    assert r.returncode != 0 and "no such folder of takes" in r.stderr
    r = subprocess.run(["bash", str(SCRIPT), str(REPO), "/tmp/x", "--vq-epochs", "many"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "whole number" in r.stderr


def needs_tools():
    if not BIN.exists():
        pytest.skip(f"{BIN} not built (cargo build --release)")
    if not (REPO / "models" / "default" / "text_encoder.onnx").exists():
        pytest.skip("models/default/text_encoder.onnx missing (scripts/setup.sh exports it)")


def test_stops_at_an_unusable_corpus(tmp_path):
    needs_tools()
    takes = tmp_path / "takes"
    takes.mkdir()
    write_bvh(takes / "a.bvh", 60, 1 / 60)  # no a.wav
    r = subprocess.run(["bash", str(SCRIPT), str(takes), str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode != 0
    assert "corpus check found the takes unusable" in r.stderr
    assert 'stage "check" failed' in r.stderr
    assert not (tmp_path / "out" / "work" / "train.safetensors").exists()


def smoke_corpus(tmp_path: Path) -> Path:
    if BEAT.is_dir():
        return BEAT
    if not shutil.which("espeak-ng"):
        pytest.skip("neither ../shared/data/beat nor espeak-ng (for a synthetic corpus)")
    out = tmp_path / "synth"
    subprocess.run([str(BIN), "synth-corpus", "--out", str(out), "--minutes", "1", "--seed", "3"], check=True)
    return out


def test_smoke_run_end_to_end_and_resume(tmp_path):
    needs_tools()
    takes = smoke_corpus(tmp_path)
    out = tmp_path / "own"
    r = subprocess.run(["bash", str(SCRIPT), str(takes), str(out), "--smoke"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    db = out / "own.qpgdb"
    assert db.exists()
    for role in ("vqvae_encoder", "vqvae_decoder", "phase_encoder", "audio_quantizer", "text_encoder"):
        assert (out / "models" / f"{role}.onnx").exists(), role
    q = json.loads((out / "work" / "vqvae" / "quality.json").read_text())
    assert q["epochs"] == 1 and q["train"]["codebook_size"] == 16
    timings = [line.split("\t") for line in (out / "timings.tsv").read_text().splitlines()]
    stages = [t[0] for t in timings]
    assert stages == ["check", "export", "vqvae", "phase", "models", "db", "generate", "total"]
    gen = {t[0]: t[1] for t in timings}["generate"]
    if gen == "done":
        bvh = next((out / "generated").glob("*.bvh"))
        assert "covers the audio" in (out / "generated" / (bvh.stem + ".check.txt")).read_text()
    else:
        assert gen == "unavailable"
    # a second run skips every stage that has its outputs
    r = subprocess.run(["bash", str(SCRIPT), str(takes), str(out), "--smoke"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-4000:]
    status = {t[0]: t[1] for t in (line.split("\t") for line in (out / "timings.tsv").read_text().splitlines())}
    for stage in ("export", "vqvae", "phase", "models", "db"):
        assert status[stage] == "skipped", (stage, status)
