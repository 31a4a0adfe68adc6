"""The FGD motion autoencoder: positions reader, windows, training, ONNX export (CPU, seconds)."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from safetensors.numpy import save_file  # noqa: E402

from qpgesture_models import cards  # noqa: E402
from qpgesture_models import motion_ae as ma  # noqa: E402
from qpgesture_models import train_motion_ae as tma  # noqa: E402


def synthetic_take(seed: int, frames: int, fps: float = 30.0) -> np.ndarray:
    """[T, 15, 3] cm: one 'speaker' (rest offsets and a fixed 3 -> 45 mixing of three
    oscillators, shared by every take) driven by oscillators whose frequencies and phases vary
    with the take: low-rank, smooth motion, as real joints move together."""
    speaker = np.random.default_rng(100)
    base = speaker.uniform(-40, 40, size=(1, 45))
    mix = speaker.normal(0, 5, size=(3, 45))
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / fps
    f = rng.uniform(0.3, 1.5, size=(1, 3))
    ph = rng.uniform(0, 2 * np.pi, size=(1, 3))
    x = base + np.sin(2 * np.pi * f * t + ph) @ mix
    return x.reshape(frames, 15, 3).astype(np.float32)


def write_positions(path, takes: dict, fps="30", joints=None, units="cm", json_joints=False):
    names = list(joints or ma.JOINTS)
    meta = {"fps": fps, "joints": json.dumps(names) if json_joints else ",".join(names), "units": units}
    save_file({f"positions/{k}": np.ascontiguousarray(v) for k, v in takes.items()}, str(path), metadata=meta)
    return path


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("mae")
    takes = {f"take_{i}": synthetic_take(i, 300) for i in range(4)}
    pos = write_positions(d / "pos.safetensors", takes)
    cfg = ma.MotionAEConfig(epochs=6, batch=8, lr=1e-3)
    m = tma.train(pos, d / "run", seed=3, threads=1, progress=False, config=cfg)
    return d, pos, m


def test_reader_reorders_joints_converts_units_and_resamples(tmp_path):
    x = synthetic_take(0, 61, fps=60)                   # 1 s at 60 fps
    perm = list(reversed(range(15)))
    names = [ma.JOINTS[i] for i in perm]
    p = write_positions(tmp_path / "p.safetensors", {"b": x[:, perm] / 100.0, "a": x[:, :]},
                        fps="60", joints=names, units="m")
    # "a" is stored in canonical order but metadata says the reversed order and metres:
    got = ma.load_positions(p)
    assert got.names == ["a", "b"]
    assert got.fps == 30 and got.source_fps == 60.0
    # 61 frames at 60 fps span 1 s -> 31 frames at 30 fps, every other source frame
    assert got.takes[1].shape == (31, 45)
    np.testing.assert_allclose(got.takes[1], x[::2].reshape(31, 45), rtol=1e-5, atol=1e-4)
    # "a" read through the reversed joint list: joint 0 of the result is stored joint 14, x100
    np.testing.assert_allclose(got.takes[0][:, 0:3], 100 * x[::2, 14], rtol=1e-5, atol=1e-3)
    assert len(got.sha256) == 64
    # The joint list as `qpgesture corpus positions` writes it: a JSON array.
    q = write_positions(tmp_path / "q.safetensors", {"b": x[:, perm] / 100.0}, fps="60",
                        joints=names, units="m", json_joints=True)
    np.testing.assert_allclose(ma.load_positions(q).takes[0], got.takes[1], rtol=0, atol=0)


def test_reader_rejects_bad_files(tmp_path):
    with pytest.raises(ma.PositionsError, match="no such"):
        ma.load_positions(tmp_path / "absent.safetensors")
    save_file({"frames": np.zeros((3, 45), np.float32)}, str(tmp_path / "x.safetensors"))
    with pytest.raises(ma.PositionsError, match="positions/<take>"):
        ma.load_positions(tmp_path / "x.safetensors")
    write_positions(tmp_path / "y.safetensors", {"a": np.zeros((10, 14, 3), np.float32)})
    with pytest.raises(ma.PositionsError, match="shape"):
        ma.load_positions(tmp_path / "y.safetensors")
    write_positions(tmp_path / "z.safetensors", {"a": np.zeros((10, 15, 3), np.float32)},
                    joints=ma.JOINTS[:14] + ["Hips"])
    with pytest.raises(ma.PositionsError, match="LeftHand"):
        ma.load_positions(tmp_path / "z.safetensors")


def test_windows_and_split():
    x = np.arange(100 * 2, dtype=np.float32).reshape(100, 2)
    w = ma.take_windows(x, 64, 8)
    # starts 0, 8, 16, 24, 32 (32 + 64 = 96 <= 100; 40 + 64 > 100)
    assert w.shape == (5, 64, 2)
    assert w[4, 0, 0] == x[32, 0]
    assert ma.take_windows(x[:63], 64, 8).shape == (0, 64, 2)
    # 10 originals, 1 held out: floor(1 * 10 / 2) = original 5; its mirror goes with it
    names = [f"t{i}" for i in range(10)] + ["t5_mirror"]
    tr, va = ma.split_takes(sorted(names), 0.1)
    assert [sorted(names)[i] for i in va] == ["t5", "t5_mirror"]
    assert len(tr) == 9


def test_shapes_and_baked_normalisation():
    cfg = ma.MotionAEConfig()
    rng = np.random.default_rng(0)
    mean = rng.normal(0, 30, 45).astype(np.float32)
    std = rng.uniform(1, 5, 45).astype(np.float32)
    torch.manual_seed(0)
    m = ma.MotionAutoencoder(cfg, mean=mean, std=std).eval()
    raw = torch.from_numpy((mean + std * rng.normal(size=(3, 64, 45))).astype(np.float32))
    with torch.no_grad():
        z = m.encode(raw)
        assert z.shape == (3, 32)
        assert m(raw).shape == (3, 64, 45)
        z_norm = m.encode_normalised((raw - torch.from_numpy(mean)) / torch.from_numpy(std))
    torch.testing.assert_close(z, z_norm)


def test_training_is_deterministic_and_reduces_loss(tiny_run, tmp_path):
    d, pos, m = tiny_run
    hist = json.loads((d / "run" / "metrics.json").read_text())["history"]
    assert len(hist) == 6
    assert hist[-1]["train_loss"] < 0.8 * hist[0]["train_loss"]
    assert hist[-1]["val_loss"] < 0.8 * hist[0]["val_loss"]
    assert m["val_windows"] > 0 and np.isfinite(m["val_mae_cm"])
    cfg = ma.MotionAEConfig(epochs=6, batch=8, lr=1e-3)
    tma.train(pos, tmp_path / "again", seed=3, threads=1, progress=False, config=cfg)
    a = torch.load(d / "run" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "again" / "checkpoint.pt", weights_only=False)["model"]
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_resume_continues_to_the_same_weights(tiny_run, tmp_path):
    d, pos, _ = tiny_run
    cfg = ma.MotionAEConfig(epochs=3, batch=8, lr=1e-3)
    tma.train(pos, tmp_path / "r", seed=3, threads=1, progress=False, config=cfg)
    tma.train(pos, tmp_path / "r", epochs=6, resume=True, threads=1, progress=False)
    a = torch.load(d / "run" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "r" / "checkpoint.pt", weights_only=False)["model"]
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_export_matches_torch_and_card(tiny_run, tmp_path):
    d, _, _ = tiny_run
    onnx_path, card_path = tma.export_motion_encoder(d / "run" / "checkpoint.pt", tmp_path)
    assert onnx_path.name == "motion_encoder.onnx" and card_path.name == "motion_encoder.json"
    card = cards.check_card(card_path)
    assert card["role"] == "motion_encoder"
    assert card["inputs"] == [{"name": "positions", "dtype": "float32", "shape": ["B", 64, 45]}]
    assert card["outputs"] == [{"name": "latent", "dtype": "float32", "shape": ["B", 32]}]
    assert card["params"] == {"window": 64, "fps": 30, "stride": 8, "latent_dim": 32,
                              "joints": ma.JOINTS, "units": "cm"}
    assert card["training"]["data"][0]["sha256"] == ma.load_positions(d / "pos.safetensors").sha256
    assert card["training"]["metrics"]["epochs"] == 6
    # raw cm in ONNX == torch's encoder on the normalised input (normalisation is in the graph)
    model, st = tma.load_model(d / "run" / "checkpoint.pt")
    raw = np.stack([ma.take_windows(synthetic_take(9, 200).reshape(200, 45))[k] for k in (0, 5, 10, 15, 17)])
    got = cards.run_onnx(onnx_path, {"positions": raw})["latent"]
    with torch.no_grad():
        xn = (torch.from_numpy(raw) - torch.from_numpy(st["mean"])) / torch.from_numpy(st["std"])
        want = model.encode_normalised(xn).numpy()
    assert got.shape == (5, 32)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)
