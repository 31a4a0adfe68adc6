"""mel-pq: the ONNX graph equals the numpy reference, follows the token-count rule, and a
stream cut into random chunks gives exactly the batch tokens."""

import json

import numpy as np
import pytest

from qpgesture_models import audio_melpq as mp
from qpgesture_models import audio_pq as apq
from qpgesture_models import cards


def speechlike(seconds: float, seed: int) -> np.ndarray:
    """Noise with a moving resonance and a syllable-rate envelope, some silence."""
    rng = np.random.default_rng(seed)
    n = int(seconds * 16000)
    t = np.arange(n) / 16000
    f0 = 120 + 40 * np.sin(2 * np.pi * 0.7 * t)
    voiced = np.sign(np.sin(2 * np.pi * np.cumsum(f0) / 16000)) * 0.05
    env = np.clip(np.sin(2 * np.pi * 4 * t + rng.uniform(0, 6)), 0, None) ** 2
    x = (voiced + 0.02 * rng.standard_normal(n)) * env
    x[: n // 10] *= 1e-3
    x[: n // 20] = 0.0  # digital silence
    x[n // 20:] += 1e-4 * rng.standard_normal(n - n // 20)
    return x.astype(np.float32)


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    train = np.concatenate([speechlike(4, 1), (0.05 * rng.standard_normal(16000)).astype(np.float32)])
    x = mp.numpy_logmel(train)
    mean, std = apq.fit_standardization(x)
    books = apq.fit_codebooks((x - mean) / std, mp.SPLITS, 64, seed=0)
    return mean, std, books, mp._runner(mp.build_quantizer(mean, std, books))


def test_mel_filters_shape_and_coverage():
    fb = mp.mel_filters()
    assert fb.shape == (80, 257)
    assert (fb.sum(1) > 0).all()  # no empty filter at 512-point resolution


def test_features_match_numpy():
    w = speechlike(1.3, 5)
    got = mp._runner(mp.build_features())(w[None])[0]
    want = mp.numpy_logmel(w)
    assert got.shape == want.shape == ((len(w) - 400) // 160 + 1, 80)
    assert np.abs(got - want).max() < 1e-3


def test_tokens_match_numpy(fitted):
    mean, std, books, q = fitted
    w = speechlike(2.0, 7)
    got = q(w[None])[0]
    want = mp.numpy_tokens(w, mean, std, books)
    assert got.shape == want.shape and got.dtype == np.int64
    # float32 vs float64: where they differ the two codes must be a near-tie
    x = (mp.numpy_logmel(w) - mean) / std
    _, d = mp.og.numpy_pq(x, books, mp.SPLITS)
    tt, gg = np.meshgrid(np.arange(len(got)), np.arange(2), indexing="ij")
    gap = d[tt, gg, got] - d[tt, gg, want]
    assert (gap <= 1e-3 * (1 + np.abs(d[tt, gg, want]))).all()
    assert (got == want).mean() > 0.99


@pytest.mark.parametrize("n", [0, 1, 399, 400, 401, 559, 560, 16000])
def test_token_count_rule(fitted, n):
    q = fitted[3]
    out = q(np.zeros((1, n), np.float32))
    assert out.shape == (1, max(0, (n - 400) // 160 + 1), 2)


def test_stream_chunks_equal_batch(fitted):
    q = fitted[3]
    rng = np.random.default_rng(123)
    w = speechlike(3.0, 9)
    batch = q(w[None])[0]
    for trial in range(25):
        hi = [3, 50, 400, 1600, 9000][trial % 5]
        chunks = rng.integers(1, hi + 1, size=len(w))
        got = apq.stream(q, w, chunks, rf=400, hop=160)
        assert got.shape == batch.shape, trial
        assert (got == batch).all(), trial


def test_fit_writes_card(tmp_path):
    takes = [speechlike(3.0, 11), speechlike(2.5, 12)]
    s = apq.AudioSet(takes, ["a", "b"], [{"name": "synthetic-test", "seed": 1, "sha256": "0"}])
    m = mp.fit(s, tmp_path, seed=3, max_frames=4000, k=48)
    card = cards.check_card(tmp_path / "audio_quantizer.json")
    p = card["params"]
    assert card["role"] == "audio_quantizer" and card["name"] == "mel-pq"
    assert (p["kind"], p["groups"], p["hop"], p["receptive_field"], p["token_rate"]) == \
        ("mel-pq", [48, 48], 160, 400, 100)
    assert card["probe"]["outputs"]["tokens"]["shape"] == [1, 98, 2]
    for g in ("group0", "group1"):
        assert 1.0 <= m["held_out"][g]["perplexity"] <= 48
        assert 0 < m["held_out"][g]["usage"] <= 1
    assert json.loads((tmp_path / "audio_quantizer.json").read_text())["training"]["metrics"]
