"""tensors.py: reading the FORMATS.md layout, take ranges, the held-out split, the angle metric."""

import numpy as np
import pytest

from qpgesture_models import tensors as T


@pytest.fixture(scope="module")
def tfile(tmp_path_factory):
    return T.fake(tmp_path_factory.mktemp("t") / "fake.safetensors",
                  take_lengths=(120, 100, 90, 80, 70, 60, 50, 130, 110, 95, 85), seed=3)


def test_load_layout(tfile):
    t = T.load(tfile, audio=True)
    assert t.n_takes == 22 and t.frames.shape == (t.take_frames[-1], 135)
    assert t.frames.dtype == np.float32 and t.take_frames.dtype == np.int64
    assert t.take_range(1) == (120, 220)
    assert t.clip_ranges(0) == [(0, 120)]
    assert t.corpus_sha256 == "ab" * 32 and t.fps == 60
    assert t.audio is not None and t.take_audio.shape == (22, 2)
    # de-standardised frames are rotations
    raw = (t.frames * t.std + t.mean).reshape(-1, 15, 3, 3).astype(np.float64)
    np.testing.assert_allclose(raw @ np.swapaxes(raw, -1, -2), np.broadcast_to(np.eye(3), raw.shape), atol=1e-5)
    d = t.describe()
    assert d["sha256"] == "ab" * 32 and len(d["takes"]) == 22
    assert abs(d["minutes"] - sum((120, 100, 90, 80, 70, 60, 50, 130, 110, 95, 85)) / 3600) < 1e-3


def test_split_holds_out_mirrors(tfile):
    t = T.load(tfile)
    orig = t.original_of()
    assert orig[:11] == list(range(11)) and orig[11:] == list(range(11))
    s = T.split(t, 0.1)
    assert s.kind == "take"
    assert len(s.val_takes) == 2  # one original (11 * 0.1 -> 1) and its mirror
    o = s.val_takes[0]
    assert s.val_takes == [o, o + 11]
    train_frames = set()
    for a, b in s.train:
        train_frames.update(range(a, b))
    for a, b in s.val:
        assert not train_frames & set(range(a, b))
    assert sum(b - a for a, b in s.train) + sum(b - a for a, b in s.val) == t.frames.shape[0]
    assert T.split(t, 0.1).val_takes == s.val_takes  # deterministic


def test_single_take_tail_split(tmp_path):
    t = T.load(T.fake(tmp_path / "one.safetensors", take_lengths=(200,), seed=1))
    s = T.split(t, 0.1)
    assert s.kind == "tail" and s.train == [(0, 180), (200, 380)] and s.val == [(180, 200), (380, 400)]


def test_windows_and_crops(tfile):
    segs = [(0, 10), (20, 25)]
    np.testing.assert_array_equal(T.window_starts(segs, 5), [0, 1, 2, 3, 4, 5, 20])
    rng = np.random.default_rng(0)
    st = T.random_crops(segs, 5, 50, rng)
    assert all((s <= 5) or s == 20 for s in st)
    x = np.arange(30)[:, None]
    assert T.gather(x, np.array([2, 20]), 3)[:, :, 0].tolist() == [[2, 3, 4], [20, 21, 22]]


def test_joint_angle_error(tfile):
    t = T.load(tfile)
    x = t.frames[:50]
    assert T.joint_angle_error_deg(x, x, t.mean, t.std) < 1e-3
    # rotate every joint by 10 degrees about z: error 10
    c, s_ = np.cos(np.radians(10)), np.sin(np.radians(10))
    rz = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    raw = (x * t.std + t.mean).reshape(-1, 15, 3, 3) @ rz
    y = ((raw.reshape(-1, 135) - t.mean) / t.std).astype(np.float32)
    assert abs(T.joint_angle_error_deg(y, x, t.mean, t.std) - 10.0) < 1e-3


def test_bad_format(tmp_path):
    p = T.write(tmp_path / "bad.safetensors", frames=np.zeros((4, 135)), velocity=np.zeros((4, 135)),
                mean=np.zeros(135), std=np.ones(135), take_frames=np.array([0, 4]),
                clips=np.array([[0, 0, 4]]), takes=[{"name": "a"}], extra_metadata={"format": "x"})
    with pytest.raises(T.TensorsError, match="format"):
        T.load(p)
