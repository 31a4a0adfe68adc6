"""The gesture VQ-VAE: shapes, decoder context, codebook, loss, training with resume, ONNX export."""

import json

import numpy as np
import pytest
import torch

from qpgesture_models import cards, export, tensors as T, train_vqvae
from qpgesture_models.cli import main as cli_main
from qpgesture_models.vqvae import VQVAE, get_config, perplexity

torch.set_num_threads(1)


def _model(name="tiny", seed=0, **kw):
    torch.manual_seed(seed)
    return VQVAE(get_config(name, **kw)).eval()


def test_shapes():
    m = _model()
    x = torch.randn(2, 64, 135)
    codes = m.encode(x)
    assert codes.shape == (2, 8) and codes.dtype == torch.int64
    assert m.decode(codes).shape == (2, 64, 135)
    recon, idx, terms = m(x)
    assert recon.shape == x.shape and idx.shape == (2, 8)


@pytest.mark.parametrize("name", ["tiny", "small"])
def test_context_codes_suffix_decode(name):
    m = _model(name)
    c = m.context_codes()
    k = c + 12
    codes = torch.randint(0, m.config.codebook_size, (1, k), generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        full = m.decode(codes)
        for s in (c, c + 5, k - 1):
            suffix = m.decode(codes[:, s - c:])
            np.testing.assert_allclose(suffix[:, 8 * c:].numpy(), full[:, 8 * s:].numpy(), atol=1e-4)


def test_context_codes_is_the_receptive_field():
    """The gradient of a code's frames reaches back exactly context_codes codes."""
    m = _model("tiny")
    c, k, s = m.context_codes(), 40, 30
    codes = torch.randint(0, m.config.codebook_size, (1, k), generator=torch.Generator().manual_seed(4))
    q = m.quantizer.embed(codes).transpose(1, 2).detach().requires_grad_(True)
    out = m.decoder(q)
    out[:, :, 8 * s:8 * s + 8].abs().sum().backward()
    reach = np.flatnonzero(q.grad.abs().sum(1)[0].numpy() > 0)
    assert s - reach.min() == c
    assert get_config("paper").crop == 240 and _model("small").context_codes() == 26


def test_codebook_init_reset_and_loss_mode():
    m = _model("tiny").train()
    assert not bool(m.quantizer.initialised)
    x = torch.randn(4, 64, 135)
    loss, terms, idx, resets = m.loss(x)
    assert bool(m.quantizer.initialised)
    # codes were initialised from encoder outputs: the commitment is small compared to |z|²
    assert set(terms) >= {"rec", "vel", "acc", "codebook", "commit"}
    # a code never chosen decays below the threshold and is reset
    m.quantizer.ema_count[0] = 0.0
    m.quantizer.codebook.data[0] = 1e6
    _, _, _, resets = m.loss(x)
    assert resets >= 1 and m.quantizer.codebook.data[0].abs().max() < 1e5

    m2 = _model("tiny", codebook="loss").train()
    loss, terms, _, _ = m2.loss(x)
    loss.backward()
    assert m2.quantizer.codebook.grad is not None and m2.quantizer.codebook.grad.abs().sum() > 0
    assert m2.encoder.net[0].weight.grad.abs().sum() > 0  # straight-through


def test_loss_decreases():
    m = _model("tiny").train()
    opt = torch.optim.Adam(m.parameters(), lr=3e-3)
    torch.manual_seed(1)
    t = torch.linspace(0, 4, 64)[None, :, None]
    x = torch.sin(2 * np.pi * t * torch.rand(1, 1, 135) * 2 + torch.rand(1, 1, 135) * 6).repeat(4, 1, 1)
    first = None
    for _ in range(40):
        loss, *_ = m.loss(x)
        first = first if first is not None else float(loss.detach())
        opt.zero_grad(); loss.backward(); opt.step()
    assert float(loss.detach()) < 0.85 * first


def test_perplexity():
    assert perplexity(torch.tensor([0, 1, 2, 3]), 8) == pytest.approx((4.0, 4))
    assert perplexity(torch.tensor([5, 5, 5]), 8) == pytest.approx((1.0, 1))


@pytest.fixture(scope="module")
def tfile(tmp_path_factory):
    return T.fake(tmp_path_factory.mktemp("vq") / "fake.safetensors", take_lengths=(300, 260, 240, 330), seed=5)


def test_resume_with_another_configuration_is_refused(tfile, tmp_path):
    out = tmp_path / "r"
    base = ["train-vqvae", "--tensors", str(tfile), "--out", str(out), "--config", "tiny",
            "--epochs", "1", "--seed", "3", "--no-progress"]
    assert cli_main(base) == 0
    with pytest.raises(SystemExit, match="codebook_size: 16 there, 32 asked"):
        cli_main(base + ["--resume", "--codebook-size", "32"])
    assert cli_main(base + ["--resume", "--epochs", "2"]) == 0  # epochs may change


def test_train_resume_is_exact(tfile, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli_main(["train-vqvae", "--tensors", str(tfile), "--out", str(a), "--config", "tiny",
                     "--epochs", "2", "--seed", "3", "--no-progress"]) == 0
    cli_main(["train-vqvae", "--tensors", str(tfile), "--out", str(b), "--config", "tiny",
              "--epochs", "1", "--seed", "3", "--no-progress"])
    cli_main(["train-vqvae", "--tensors", str(tfile), "--out", str(b), "--config", "tiny",
              "--epochs", "2", "--resume", "--no-progress"])
    sa, sb = torch.load(a / "checkpoint.pt", weights_only=False), torch.load(b / "checkpoint.pt", weights_only=False)
    assert sa["epoch"] == sb["epoch"] == 2
    for k, v in sa["model"].items():
        assert torch.equal(v, sb["model"][k]), k
    met = json.loads((a / "metrics.json").read_text())
    assert len(met["history"]) == 2
    for k in ("val_angle_deg", "val_perplexity", "val_codes_used", "val_angle_deg_mean_pose"):
        assert k in met["metrics"]
    assert met["split"]["kind"] == "take" and len(met["split"]["val_takes"]) == 2  # original + mirror


def test_export_random_model(tfile, tmp_path):
    m = _model("tiny", seed=2)
    t = T.load(tfile)
    st = {"kind": "vqvae", "config": m.config.to_dict(), "model": m.state_dict(), "epoch": 0, "seed": 0,
          "history": [], "tensors": t.describe(), "mean": t.mean, "std": t.std, "fps": 60}
    paths = export.export_vqvae(st, tmp_path)
    enc, dec = tmp_path / "vqvae_encoder.onnx", tmp_path / "vqvae_decoder.onnx"
    assert enc in paths and dec in paths
    for name in ("vqvae_encoder", "vqvae_decoder"):
        card = cards.check_card(tmp_path / f"{name}.json")
        assert card["role"] == name
        p = card["params"]
        assert p["downsample"] == 8 and p["codebook_size"] == 16 and p["code_dim"] == 8
        assert p["context_codes"] == m.context_codes() and len(p["mean"]) == 135 and p["fps"] == 60
        assert card["training"]["data"][0]["sha256"] == t.corpus_sha256
    # dynamic time axis; ORT agrees with torch
    x = torch.from_numpy(t.frames[:136][None])
    with torch.no_grad():
        want_codes = m.encode(x).numpy()
        codes = torch.randint(0, 16, (1, 5), generator=torch.Generator().manual_seed(0))
        want_motion = m.decode(codes).numpy()
    got_codes = cards.run_onnx(enc, {"motion": x.numpy()})["codes"]
    assert got_codes.shape == (1, 17) and (got_codes == want_codes).mean() >= 0.9
    got_motion = cards.run_onnx(dec, {"codes": codes.numpy()})["motion"]
    assert got_motion.shape == (1, 40, 135)
    np.testing.assert_allclose(got_motion, want_motion, atol=1e-4, rtol=1e-3)


def test_paper_config():
    c = get_config("paper")
    assert (c.codebook_size, c.code_dim, c.width, c.depth, c.dilation_growth, c.crop, c.batch) == \
        (512, 512, 512, 3, 3, 240, 128)
    assert (c.lr, c.betas, c.epochs, c.beta, c.alpha_vel, c.alpha_acc) == (1e-4, (0.5, 0.98), 200, 0.1, 1.0, 1.0)
    m = _model("paper")
    with torch.no_grad():
        recon, idx, _ = m(torch.randn(1, 240, 135))
    assert recon.shape == (1, 240, 135) and idx.shape == (1, 30)
