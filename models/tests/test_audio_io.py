"""Reading training audio: WAV encodings, resampling, the training-tensors file, the tail split
and the code metrics."""

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from qpgesture_models import audio_pq as apq

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"


def write_wav(path, data: bytes, tag: int, ch: int, rate: int, bits: int):
    fmt = struct.pack("<HHIIHH", tag, ch, rate, rate * ch * bits // 8, ch * bits // 8, bits)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"LIST" + struct.pack("<I", 3) \
        + b"abc\0" + b"data" + struct.pack("<I", len(data)) + data
    Path(path).write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)


def test_wav_encodings(tmp_path):
    x = np.sin(np.arange(1600) * 0.05) * 0.5
    pcm16 = np.round(x * 32767).astype("<i2")
    write_wav(tmp_path / "a.wav", pcm16.tobytes(), 1, 1, 16000, 16)
    write_wav(tmp_path / "b.wav", x.astype("<f4").tobytes(), 3, 1, 16000, 32)
    stereo = np.stack([pcm16, pcm16], 1)
    write_wav(tmp_path / "c.wav", stereo.tobytes(), 1, 2, 16000, 16)
    v = np.round(x * (2 ** 23 - 1)).astype(np.int64) & 0xFFFFFF
    b24 = np.stack([v & 255, (v >> 8) & 255, v >> 16], 1).astype(np.uint8).tobytes()
    write_wav(tmp_path / "d.wav", b24, 1, 1, 16000, 24)
    for name in "abcd":
        y = apq.read_wav(tmp_path / f"{name}.wav")
        assert y.dtype == np.float32 and len(y) == 1600
        assert np.abs(y - x).max() < 1e-4, name


def test_wav_resampled(tmp_path):
    t = np.arange(48000) / 48000
    x = (0.5 * np.sin(2 * np.pi * 440 * t)).astype("<f4")
    write_wav(tmp_path / "r.wav", x.tobytes(), 3, 1, 48000, 32)
    y = apq.read_wav(tmp_path / "r.wav")
    assert len(y) == 16000
    ref = 0.5 * np.sin(2 * np.pi * 440 * np.arange(16000) / 16000)
    assert np.abs(y[200:-200] - ref[200:-200]).max() < 1e-2


def test_load_wavs_hash_and_split(tmp_path):
    x = np.zeros(16000, "<i2")
    write_wav(tmp_path / "x.wav", x.tobytes(), 1, 1, 16000, 16)
    s = apq.load_wavs([tmp_path])
    assert s.names == ["x"] and len(s.data[0]["sha256"]) == 64
    train, val = apq.split_tail(s, 0.1)
    assert len(train[0]) == 14400 and len(val[0]) == 1600


def test_load_tensors(tmp_path):
    from safetensors.numpy import save_file

    audio = np.arange(100, dtype=np.float32)
    takes = [{"name": "t0", "mirrored": False}, {"name": "t1", "mirrored": False},
             {"name": "t0", "mirrored": True}]
    save_file({"audio": audio, "take_audio": np.array([[0, 60], [60, 100], [0, 60]], np.int64)},
              str(tmp_path / "t.safetensors"),
              metadata={"format": "qpgesture-tensors/1", "corpus_sha256": "ab",
                        "takes": json.dumps(takes)})
    s = apq.load_tensors(tmp_path / "t.safetensors")
    assert s.names == ["t0", "t1"] and [len(t) for t in s.takes] == [60, 40]
    assert s.data[0]["corpus_sha256"] == "ab"


def test_code_metrics():
    t = np.stack([np.arange(100) % 4, np.zeros(100, np.int64)], 1)
    m = apq.code_metrics(t, [4, 4])
    assert m["group0"]["usage"] == 1.0 and abs(m["group0"]["perplexity"] - 4) < 1e-9
    assert m["group1"]["usage"] == 0.25 and abs(m["group1"]["perplexity"] - 1) < 1e-9


@pytest.mark.skipif(not SHARED.is_dir(), reason=f"{SHARED} absent: real-take audio not checked")
def test_real_takes():
    beat = apq.read_wav(SHARED / "beat" / "2_scott_0_1_1.wav")      # 16 kHz float
    zeggs = apq.read_wav(SHARED / "zeggs" / "067_Speech_2_x_1_0.wav")  # 16 kHz int16
    for x in (beat, zeggs):
        assert len(x) > 30 * 16000 and 0.01 < np.abs(x).max() <= 1.0


def test_cli_commands_registered():
    from qpgesture_models import cli

    p = cli.build_parser()
    a = p.parse_args(["fit-mel-pq", "--wav", "x.wav", "--out", "o", "--seed", "2"])
    assert a.seed == 2 and a.codes == 16 and a.func.__module__.endswith("audio_melpq")
    a = p.parse_args(["fit-oww-kmeans", "--tensors", "t.safetensors", "--out", "o"])
    assert a.func.__module__.endswith("audio_oww")
    a = p.parse_args(["export-vq-wav2vec", "--checkpoint", "c.pt", "--out", "o"])
    assert a.context_frames == 0 and a.func.__module__.endswith("vq_wav2vec")
    a = p.parse_args(["export-text-encoder", "--out", "o"])
    assert a.weights == "fp32" and a.func.__module__.endswith("text_encoder")


def test_tensors_and_wavs_together(tmp_path):
    import argparse

    from safetensors.numpy import save_file

    from qpgesture_models.audio_melpq import load_audio

    save_file({"audio": np.zeros(50, np.float32), "take_audio": np.array([[0, 50]], np.int64)},
              str(tmp_path / "t.safetensors"), metadata={"takes": json.dumps([{"name": "s"}])})
    write_wav(tmp_path / "w.wav", np.zeros(30, "<i2").tobytes(), 1, 1, 16000, 16)
    a = argparse.Namespace(tensors=str(tmp_path / "t.safetensors"), wav=[str(tmp_path / "w.wav")],
                           data_name="synthetic", data_seed=7)
    s = load_audio(a)
    assert [len(t) for t in s.takes] == [50, 30] and s.names == ["s", "w"]
    assert s.data[0]["name"] == "synthetic" and s.data[0]["seed"] == 7
    assert s.data[1]["name"] == "wav files"
