"""oww-kmeans: openwakeword 0.5.1's bundled front end composed with k-means; the token rule
(hop 1280, receptive field 12512) holds exactly, chunked streams give the batch tokens."""

import numpy as np
import pytest

pytest.importorskip("openwakeword", reason="openwakeword not installed "
                    "(pip install --no-deps openwakeword==0.5.1); oww-kmeans tests skipped")

from qpgesture_models import audio_oww as ow  # noqa: E402
from qpgesture_models import audio_pq as apq  # noqa: E402
from qpgesture_models import cards  # noqa: E402

from test_audio_melpq import speechlike  # noqa: E402


@pytest.fixture(scope="module")
def feats():
    return ow._runner(ow.build_features())


@pytest.fixture(scope="module")
def quant(feats):
    w = speechlike(8.0, 21)
    x = apq.run_long(feats, w, ow.RF, ow.HOP)
    mean, std = apq.fit_standardization(x)
    books = apq.fit_codebooks((x - mean) / std, ow.SPLITS, 16, seed=0)
    return ow._runner(ow.build_quantizer(mean, std, books))


def test_geometry():
    assert (ow.HOP, ow.RF) == (1280, 12512)


def test_features_match_openwakeword_pipeline(feats):
    w = speechlike(3.0, 22)
    got = feats(w[None])[0]
    want = ow.reference_embeddings(w)
    assert got.shape == want.shape == ((len(w) - ow.RF) // ow.HOP + 1, 96)
    assert np.abs(got - want).max() < 1e-3 * (1 + np.abs(want).max())


def test_features_match_openwakeword_audiofeatures(feats):
    utils = pytest.importorskip("openwakeword.utils")
    af = utils.AudioFeatures(inference_framework="onnx")
    rng = np.random.default_rng(3)
    pcm = (3000 * rng.standard_normal(16000 * 2)).astype(np.int16)  # loud: no top-db clipping
    want = af._get_embeddings(pcm)
    got = feats(pcm[None].astype(np.float32) / 32768.0)[0]
    assert got.shape == want.shape
    assert np.abs(got - want).max() < 1e-3 * (1 + np.abs(want).max())


@pytest.mark.parametrize("n", [0, 512, 12511, 12512, 13791, 13792, 16000 * 2])
def test_token_count_rule(quant, n):
    out = quant(np.zeros((1, n), np.float32))
    assert out.shape == (1, max(0, (n - 12512) // 1280 + 1), 2)


def test_token_depends_only_on_its_window(feats):
    w = speechlike(3.0, 23)
    base = feats(w[None])[0]
    t = 3
    w2 = w.copy()
    w2[: t * ow.HOP] = 0.3
    w2[t * ow.HOP + ow.RF:] = -0.2
    assert np.array_equal(feats(w2[None])[0][t], base[t])


def test_stream_chunks_equal_batch(quant):
    rng = np.random.default_rng(7)
    w = speechlike(5.0, 24)
    batch = quant(w[None])[0]
    for trial in range(8):
        hi = [100, 1500, 14000, 40000][trial % 4]
        got = apq.stream(quant, w, rng.integers(1, hi + 1, size=len(w)), ow.RF, ow.HOP)
        assert np.array_equal(got, batch), trial


def test_fit_writes_card(tmp_path):
    s = apq.AudioSet([speechlike(16.0, 25)], ["a"], [{"name": "synthetic-test", "sha256": "0"}])
    m = ow.fit(s, tmp_path, seed=1, k=24)
    card = cards.check_card(tmp_path / "audio_quantizer.json")
    p = card["params"]
    assert (p["kind"], p["groups"], p["hop"], p["receptive_field"], p["token_rate"]) == \
        ("oww-kmeans", [24, 24], 1280, 12512, 12.5)
    assert 1.0 <= m["held_out"]["group0"]["perplexity"] <= 24


def test_the_fit_commands_default_to_their_own_codebook_sizes():
    from qpgesture_models import audio_melpq, audio_oww
    from qpgesture_models.cli import build_parser

    parser = build_parser()
    oww = parser.parse_args(["fit-oww-kmeans", "--out", "x"])
    melpq = parser.parse_args(["fit-mel-pq", "--out", "x"])
    # oww-kmeans keeps vq-wav2vec's 320 a group; mel-pq fits 16 by default
    assert (oww.codes, audio_oww.K) == (320, 320)
    assert (melpq.codes, audio_melpq.K) == (16, 16)
