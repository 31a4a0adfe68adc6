"""vq-wav2vec exporter on a randomly initialised network of fairseq's architecture and
parameter names, saved as a fake fairseq checkpoint: strict loading, torch vs ONNX tokens, the
token rule and chunked streaming."""

import numpy as np
import onnx
import pytest
import torch

from qpgesture_models import audio_pq as apq
from qpgesture_models import cards
from qpgesture_models import vq_wav2vec as vq
from qpgesture_models.audio_melpq import _runner
from qpgesture_models.vq_wav2vec_fairseq import VQ_WAV2VEC_GUMBEL, Wav2VecModel

from test_audio_melpq import speechlike

# fairseq's vq-wav2vec (Gumbel) state-dict keys, by structure
FAIRSEQ_KEYS = (
    ["feature_extractor.conv_layers.%d.0.weight" % i for i in range(8)]
    + ["feature_extractor.conv_layers.%d.2.%s" % (i, p) for i in range(8) for p in ("weight", "bias")]
    + ["vector_quantizer.vars", "vector_quantizer.weight_proj.0.0.weight",
       "vector_quantizer.weight_proj.0.0.bias", "vector_quantizer.weight_proj.1.weight",
       "vector_quantizer.weight_proj.1.bias"]
    + ["feature_aggregator.conv_layers.%d.1.%s" % (i, p) for i in range(12) for p in ("weight", "bias")]
    + ["feature_aggregator.conv_layers.%d.3.%s" % (i, p) for i in range(12) for p in ("weight", "bias")]
    + ["wav2vec_predictions.project_to_steps.weight", "wav2vec_predictions.project_to_steps.bias"]
)


@pytest.fixture(scope="module")
def fake(tmp_path_factory):
    d = tmp_path_factory.mktemp("vq")
    path = d / "vq-wav2vec-random.pt"
    model = vq.make_fake_checkpoint(path, seed=0)
    return path, model


def test_parameter_names_and_shapes(fake):
    _, model = fake
    sd = model.state_dict()
    assert sorted(sd) == sorted(FAIRSEQ_KEYS)
    assert tuple(sd["vector_quantizer.vars"].shape) == (1, 320, 256)  # combine_groups
    assert tuple(sd["vector_quantizer.weight_proj.1.weight"].shape) == (640, 1024)
    assert tuple(sd["feature_extractor.conv_layers.0.0.weight"].shape) == (512, 1, 10)
    assert tuple(sd["wav2vec_predictions.project_to_steps.weight"].shape) == (512, 512, 1, 12)


def test_strict_load_and_geometry(fake):
    path, model = fake
    ckpt = vq.load_checkpoint(path)  # weights_only, argparse.Namespace allowed
    m = vq.model_from_checkpoint(ckpt)
    assert m.geometry() == (160, 465)
    w = torch.from_numpy(speechlike(0.2, 1))[None]
    assert torch.equal(m.tokens_utterance(w), model.tokens_utterance(w))


def test_dict_args_and_cfg_checkpoints(tmp_path):
    small = {"conv_feature_layers": "[(32, 10, 5), (32, 8, 4), (32, 4, 2), (32, 1, 1)]",
             "conv_aggregator_layers": "[(32, 2, 1), (48, 3, 1)]", "vq_vars": 16,
             "prediction_steps": 3, "skip_connections_feat": True, "vq_depth": 1,
             "combine_groups": False, "project_features": "new"}
    p = tmp_path / "small.pt"
    model = vq.make_fake_checkpoint(p, small, seed=1, namespace=False)
    m = vq.model_from_checkpoint(vq.load_checkpoint(p))
    assert "feature_aggregator.residual_proj.1.weight" in m.state_dict()
    assert "project_features.conv_layers.0.1.weight" in m.state_dict()
    ckpt = {"cfg": {"model": dict(VQ_WAV2VEC_GUMBEL, **small, _name="wav2vec")},
            "model": model.state_dict()}
    vq.model_from_checkpoint(ckpt)
    with pytest.raises(RuntimeError):  # strict: a missing parameter is an error
        sd = dict(model.state_dict())
        sd.pop("vector_quantizer.vars")
        Wav2VecModel(dict(VQ_WAV2VEC_GUMBEL, **small)).load_state_dict(sd, strict=True)


def test_export_torch_vs_onnx_and_streaming(fake, tmp_path):
    path, model = fake
    card_path = vq.export(path, tmp_path)
    card = cards.check_card(card_path)
    p = card["params"]
    assert (p["kind"], p["groups"], p["hop"], p["receptive_field"], p["token_rate"]) == \
        ("vq-wav2vec", [320, 320], 160, 465, 100)
    run = _runner(onnx.load(str(tmp_path / "audio_quantizer.onnx")))
    w = speechlike(0.35, 2)
    got = run(w[None])[0]
    want, logits = vq.window_tokens_torch(model, w)
    assert got.shape == want.shape == ((len(w) - 465) // 160 + 1, 2)
    # equal, or a float32 near-tie in torch's own logits
    t, g = np.nonzero(got != want)
    gap = logits[t, g, want[t, g]] - logits[t, g, got[t, g]]
    assert (gap <= 1e-4 * (1 + np.abs(logits[t, g, want[t, g]]))).all()
    assert (got == want).mean() > 0.98
    for n in (0, 464, 465, 624, 625):
        assert run(np.zeros((1, n), np.float32)).shape == (1, max(0, (n - 465) // 160 + 1), 2)
    rng = np.random.default_rng(4)
    for trial in range(4):
        chunks = rng.integers(1, [50, 500, 3000, 8000][trial] + 1, size=len(w))
        assert np.array_equal(apq.stream(run, w, chunks, 465, 160), got), trial
