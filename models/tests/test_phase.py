"""The periodic autoencoder: DFT, periodic parameters, manifold, training with resume, ONNX export."""

import json
import math

import numpy as np
import onnx
import pytest
import torch

from qpgesture_models import cards, export, tensors as T
from qpgesture_models.cli import main as cli_main
from qpgesture_models.phase import PhaseAutoencoder, get_config

torch.set_num_threads(1)


def _model(name="tiny", seed=0):
    torch.manual_seed(seed)
    return PhaseAutoencoder(get_config(name)).eval()


def test_dft_matches_rfft():
    m = _model()
    L = torch.randn(3, 8, 240, dtype=torch.float32)
    c = torch.fft.rfft(L, dim=-1)
    np.testing.assert_allclose((L @ m.dft_cos).numpy(), c.real.numpy(), atol=1e-3)
    np.testing.assert_allclose((L @ m.dft_sin).numpy(), c.imag.numpy(), atol=1e-3)


def test_periodic_parameters_of_a_sinusoid():
    m = _model()
    t = torch.arange(240) / 60.0
    # 1.5 Hz falls on bin 6 of a 4 s window
    L = (0.7 * torch.sin(2 * math.pi * 1.5 * t + 0.3) + 0.2).expand(2, 8, 240).contiguous()
    amp, freq, off, shift = m.periodic(L)
    np.testing.assert_allclose(amp.numpy(), 0.7, rtol=1e-3)
    np.testing.assert_allclose(freq.numpy(), 1.5, rtol=1e-3)
    np.testing.assert_allclose(off.numpy(), 0.2, atol=1e-4)
    assert (shift.abs() <= 0.5 + 1e-6).all()


def test_shapes_and_manifold():
    m = _model()
    v = torch.randn(4, 240, 135)
    y, x, p = m(v)
    assert y.shape == x.shape == (4, 135, 240)
    assert p["latent"].shape == (4, 8, 240)
    man, a, f, b, s = m.encode(v)
    assert man.shape == (4, 16) and a.shape == f.shape == b.shape == s.shape == (4, 8)
    np.testing.assert_allclose(man[:, :8].detach().numpy(), (a * torch.sin(2 * math.pi * s)).detach().numpy(), atol=1e-6)
    np.testing.assert_allclose(man[:, 8:].detach().numpy(), (a * torch.cos(2 * math.pi * s)).detach().numpy(), atol=1e-6)
    loss, _ = m.loss(v)
    loss.backward()
    assert m.fc_weight.grad.abs().sum() > 0 and m.conv1.weight.grad.abs().sum() > 0


def test_normalisation_inside():
    m = _model()
    m.set_normalisation(torch.full((135,), 2.0), torch.full((135,), 0.001))
    assert float(m.in_std.min()) == pytest.approx(0.01)
    v = torch.full((1, 240, 135), 2.0)
    assert m.normalise(v).abs().max() == 0


@pytest.fixture(scope="module")
def tfile(tmp_path_factory):
    return T.fake(tmp_path_factory.mktemp("ph") / "fake.safetensors", take_lengths=(400, 300, 360, 500), seed=6)


def test_train_resume_is_exact(tfile, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    base = ["train-phase", "--tensors", str(tfile), "--config", "tiny", "--no-progress"]
    cli_main(base + ["--out", str(a), "--epochs", "2", "--seed", "4"])
    cli_main(base + ["--out", str(b), "--epochs", "1", "--seed", "4"])
    cli_main(base + ["--out", str(b), "--epochs", "2", "--resume"])
    sa, sb = torch.load(a / "checkpoint.pt", weights_only=False), torch.load(b / "checkpoint.pt", weights_only=False)
    for k, v in sa["model"].items():
        assert torch.equal(v, sb["model"][k]), k
    met = json.loads((a / "metrics.json").read_text())
    assert met["metrics"]["epochs"] == 2 and met["metrics"]["val_loss"] > 0
    # the network's normalisation is the training takes' velocity statistics
    t = T.load(tfile)
    sp = T.split(t, 0.1)
    vel = np.concatenate([t.velocity[s:e] for s, e in sp.train])
    np.testing.assert_allclose(sa["model"]["in_mean"].numpy(), vel.mean(0), rtol=1e-4, atol=1e-4)


def test_export_random_model(tfile, tmp_path):
    m = _model("tiny", seed=3)
    t = T.load(tfile)
    m.set_normalisation(t.velocity.mean(0), t.velocity.std(0))
    st = {"kind": "phase", "config": m.config.to_dict(), "model": m.state_dict(), "epoch": 0, "seed": 0,
          "history": [], "tensors": t.describe(), "fps": 60}
    export.export_phase(st, tmp_path)
    path = tmp_path / "phase_encoder.onnx"
    card = cards.check_card(tmp_path / "phase_encoder.json")
    assert card["role"] == "phase_encoder"
    assert {k: card["params"][k] for k in ("window", "channels", "fps", "input_dim")} == \
        {"window": 240, "channels": 8, "fps": 60, "input_dim": 135}
    assert [o["name"] for o in card["outputs"]] == ["manifold", "amplitude", "frequency", "offset", "shift"]
    ops = {n.op_type for n in onnx.load(str(path)).graph.node}
    assert not ops & {"DFT", "STFT"}
    # batch axis is dynamic and ORT agrees with torch on real windows
    x = T.gather(t.velocity, np.array([0, 50, 120, 700, 900]), 240)
    got = cards.run_onnx(path, {"velocity": x})
    with torch.no_grad():
        want = m.encode(torch.from_numpy(x))
    for g, w in zip((got[k] for k in export.PHASE_OUTPUTS), want):
        assert g.shape == tuple(w.shape)
        np.testing.assert_allclose(g, w.numpy(), atol=1e-4, rtol=1e-3)


def test_plot_phase(tfile, tmp_path):
    pytest.importorskip("matplotlib")
    run = tmp_path / "run"
    cli_main(["train-phase", "--tensors", str(tfile), "--config", "tiny", "--no-progress", "--out", str(run)])
    png = tmp_path / "docs" / "phase.png"
    assert cli_main(["plot-phase", "--checkpoint", str(run / "checkpoint.pt"), "--tensors", str(tfile),
                     "--out", str(png), "--seconds", "2"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_paper_config():
    c = get_config("paper")
    assert (c.window, c.channels, c.lr, c.weight_decay, c.batch, c.epochs) == (240, 8, 1e-4, 1e-4, 128, 100)
    m = _model("paper")
    with torch.no_grad():
        man, *_ = m.encode(torch.randn(2, 240, 135))
    assert man.shape == (2, 16)
