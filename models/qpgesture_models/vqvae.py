"""The gesture VQ-VAE (paper §3.1, Fig. 3, Eq. 1–4).

Layout (after Bailando / Jukebox, which the paper follows):

- Encoder E_g: Conv1d(135 → width, k3) + ReLU, then three down stages, each a strided
  Conv1d(width, width, k4, stride 2, pad 1) followed by a residual stack of `depth` dilated
  blocks (dilation `growth**i`: 1, 3, 9), then Conv1d(width → n_z, k3). T frames give ⌊T/8⌋
  latent vectors.
- Quantiser (Eq. 1): nearest code by Euclidean distance, straight-through gradient.
  `codebook="ema"` (default): the codebook follows exponential moving averages of the assigned
  encoder outputs (decay 0.99, Laplace-smoothed counts), as in Jukebox/Bailando; the Eq. 3
  codebook term then carries no gradient and is reported only. `codebook="loss"`: a learned
  codebook trained by the Eq. 3 term ||sg[g] − g_q||². Either way codes whose EMA usage falls
  below `reset_threshold` assignments per step are re-initialised from random encoder outputs of
  the current batch (dead-code reset), and the codebook is initialised from encoder outputs at
  the first training step.
- Decoder D_g: Conv1d(n_z → width, k3) + ReLU, then three up stages, each a residual stack
  (dilations reversed) followed by nearest ×2 upsampling and Conv1d(width, width, k3), then
  Conv1d(width, width, k3) + ReLU + Conv1d(width → 135, k3). K codes give 8K frames.
- Loss (Eq. 3–4): L1(Ĝ, G) + α1·L1(Ĝ′, G′) + α2·L1(Ĝ″, G″) + ||sg[g] − g_q||² + β·||g − sg[g_q]||²
  with α1 = α2 = 1, β = 0.1 (squared norms as mean squared errors, as in Jukebox).

`context_codes` (FORMATS.md): the decoder is a stack of non-causal convolutions, so a code's
frames depend on a window of neighbouring codes. With the same right edge, decoding the suffix
`codes[s - c:]` gives the same frames for `codes[s:]` as decoding all of `codes` once `c` covers
the decoder's left reach. The reach, in code units, is Σ (k−1)/2·dilation / r over the decoder's
convolutions (r = the layer's frames per code: 1, 2, 4 or 8), plus up to 1/(2r) per nearest
upsampling into resolution 2r (the floor in j → ⌊j/2⌋); `context_codes` is its ceiling.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import torch
import torch.nn as nn
import torch.nn.functional as F

FRAME_DIM = 135
DOWNSAMPLE = 8


@dataclass
class VQVAEConfig:
    name: str = "small"
    frame_dim: int = FRAME_DIM
    codebook_size: int = 512
    code_dim: int = 512
    width: int = 512
    depth: int = 3
    dilation_growth: int = 3
    downsample_stages: int = 3
    codebook: str = "ema"          # "ema" or "loss"
    ema_decay: float = 0.99
    reset_threshold: float = 1.0   # EMA assignments per step below which a code is dead
    beta: float = 0.1              # commitment weight
    alpha_vel: float = 1.0
    alpha_acc: float = 1.0
    # training
    crop: int = 240
    batch: int = 128
    lr: float = 1e-4
    betas: tuple[float, float] = (0.5, 0.98)
    epochs: int = 200
    crops_per_epoch: float = 1.0   # crops per epoch = this × train frames / crop
    lr_min_ratio: float = 1.0      # cosine decay to lr·ratio over the epochs (1.0: constant lr)
    val_fraction: float = 0.1

    def to_dict(self) -> dict:
        d = asdict(self)
        d["betas"] = list(self.betas)
        return d

    @staticmethod
    def from_dict(d: dict) -> "VQVAEConfig":
        d = dict(d)
        if "betas" in d:
            d["betas"] = tuple(d["betas"])
        known = VQVAEConfig.__dataclass_fields__
        return VQVAEConfig(**{k: v for k, v in d.items() if k in known})


CONFIGS = {
    # The paper's configuration (§4 implementation details).
    "paper": VQVAEConfig(name="paper"),
    # CPU configuration for a 20–30 minute corpus (see models/README or the card for timings):
    # narrower network, the paper's 512 codes but of width 64, shorter crops and batches, higher
    # lr decayed to a tenth. A batch assigns only 16 × 128 / 8 = 256 codes, half a use per code,
    # so the paper's dead-code threshold of 1 would reset most of the codebook at every step
    # (23,000 resets an epoch, measured); 0.05 resets only codes the encoder stopped using.
    # With 256 codes the beat strokes of the synthetic speaker were lost in decoding (docs/
    # EVALUATION.md, "natural through the VQ-VAE").
    "small": VQVAEConfig(name="small", codebook_size=512, code_dim=64, width=128, depth=3,
                         reset_threshold=0.05, crop=128, batch=16, lr=1e-3, betas=(0.9, 0.99),
                         epochs=60, crops_per_epoch=1.0, lr_min_ratio=0.1),
    # For tests only.
    "tiny": VQVAEConfig(name="tiny", codebook_size=16, code_dim=8, width=16, depth=2,
                        crop=64, batch=8, lr=1e-3, betas=(0.9, 0.99), epochs=1),
}


def get_config(name: str, **overrides) -> VQVAEConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown VQ-VAE config {name!r}; one of {sorted(CONFIGS)}")
    return replace(CONFIGS[name], **{k: v for k, v in overrides.items() if v is not None})


class ResBlock(nn.Module):
    def __init__(self, width: int, dilation: int):
        super().__init__()
        self.conv1 = nn.Conv1d(width, width, 3, padding=dilation, dilation=dilation)
        self.conv2 = nn.Conv1d(width, width, 1)

    def forward(self, x):
        return x + self.conv2(F.relu(self.conv1(F.relu(x))))


def res_stack(width: int, depth: int, growth: int, reverse: bool) -> nn.Sequential:
    dil = [growth ** i for i in range(depth)]
    if reverse:
        dil = dil[::-1]
    return nn.Sequential(*[ResBlock(width, d) for d in dil])


class Upsample2(nn.Module):
    def forward(self, x):
        return F.interpolate(x, scale_factor=2.0, mode="nearest")


class Encoder(nn.Module):
    def __init__(self, c: VQVAEConfig):
        super().__init__()
        layers: list[nn.Module] = [nn.Conv1d(c.frame_dim, c.width, 3, padding=1), nn.ReLU()]
        for _ in range(c.downsample_stages):
            layers += [nn.Conv1d(c.width, c.width, 4, stride=2, padding=1),
                       res_stack(c.width, c.depth, c.dilation_growth, reverse=False)]
        layers += [nn.Conv1d(c.width, c.code_dim, 3, padding=1)]
        self.net = nn.Sequential(*layers)

    def forward(self, x):  # [B, D, T] -> [B, n_z, T/8]
        return self.net(x)


class Decoder(nn.Module):
    def __init__(self, c: VQVAEConfig):
        super().__init__()
        layers: list[nn.Module] = [nn.Conv1d(c.code_dim, c.width, 3, padding=1), nn.ReLU()]
        for _ in range(c.downsample_stages):
            layers += [res_stack(c.width, c.depth, c.dilation_growth, reverse=True), Upsample2(),
                       nn.Conv1d(c.width, c.width, 3, padding=1)]
        layers += [nn.Conv1d(c.width, c.width, 3, padding=1), nn.ReLU(),
                   nn.Conv1d(c.width, c.frame_dim, 3, padding=1)]
        self.net = nn.Sequential(*layers)

    def forward(self, z):  # [B, n_z, K] -> [B, D, 8K]
        return self.net(z)

    def left_reach_codes(self) -> float:
        """The decoder's left receptive reach in code units (see module doc)."""
        reach, rate = 0.0, 1

        def walk(m):
            nonlocal reach, rate
            if isinstance(m, nn.Conv1d):
                k, d = m.kernel_size[0], m.dilation[0]
                reach += (k - 1) * d / 2 / rate
            elif isinstance(m, Upsample2):
                rate *= 2
                reach += 1.0 / rate
            for ch in m.children():
                walk(ch)

        walk(self.net)
        return reach


class Quantizer(nn.Module):
    def __init__(self, c: VQVAEConfig):
        super().__init__()
        self.k, self.d = c.codebook_size, c.code_dim
        self.mode = c.codebook
        self.decay = c.ema_decay
        self.threshold = c.reset_threshold
        self.codebook = nn.Parameter(torch.randn(self.k, self.d) / math.sqrt(self.d),
                                     requires_grad=(c.codebook == "loss"))
        self.register_buffer("ema_count", torch.ones(self.k))
        self.register_buffer("ema_sum", self.codebook.detach().clone())
        self.register_buffer("initialised", torch.zeros((), dtype=torch.bool))

    def distances(self, x):  # x [N, d] -> [N, K]
        cb = self.codebook
        return (x * x).sum(1, keepdim=True) - 2.0 * x @ cb.t() + (cb * cb).sum(1)[None, :]

    def codes(self, x):  # x [N, d] -> [N] int64
        return torch.argmin(self.distances(x), dim=1)

    def embed(self, idx):  # [...] -> [..., d]
        return F.embedding(idx, self.codebook)

    @torch.no_grad()
    def _random_rows(self, x, n):
        if x.shape[0] < n:
            x = x.repeat((n + x.shape[0] - 1) // x.shape[0], 1)
            x = x + torch.randn_like(x) * 0.01 / math.sqrt(self.d)
        return x[torch.randperm(x.shape[0], device=x.device)[:n]]

    @torch.no_grad()
    def _init(self, x):
        rows = self._random_rows(x, self.k)
        self.codebook.data.copy_(rows)
        self.ema_sum.copy_(rows)
        self.ema_count.fill_(1.0)
        self.initialised.fill_(True)

    @torch.no_grad()
    def _update(self, x, idx) -> int:
        """EMA update (mode "ema") and dead-code reset. Returns how many codes were reset."""
        onehot = F.one_hot(idx, self.k).type(x.dtype)  # [N, K]
        count = onehot.sum(0)
        self.ema_count.mul_(self.decay).add_(count, alpha=1 - self.decay)
        if self.mode == "ema":
            self.ema_sum.mul_(self.decay).add_(onehot.t() @ x, alpha=1 - self.decay)
            n = self.ema_count.sum()
            smoothed = (self.ema_count + 1e-5) / (n + self.k * 1e-5) * n
            self.codebook.data.copy_(self.ema_sum / smoothed[:, None])
        dead = self.ema_count < self.threshold
        nd = int(dead.sum())
        if nd:
            rows = self._random_rows(x, nd)
            self.codebook.data[dead] = rows
            self.ema_sum[dead] = rows
            self.ema_count[dead] = 1.0
        return nd

    def forward(self, z):
        """z [B, d, K] -> (z_q straight-through [B, d, K], idx [B, K], codebook term, commit term, resets)."""
        b, d, k = z.shape
        x = z.permute(0, 2, 1).reshape(-1, d)
        if self.training and not bool(self.initialised):
            self._init(x.detach())
        idx = self.codes(x.detach())
        q = self.embed(idx)
        commit = F.mse_loss(x, q.detach())
        cb_term = F.mse_loss(x.detach(), q)
        resets = 0
        if self.training:
            resets = self._update(x.detach(), idx)
        q_st = x + (q - x).detach()
        return q_st.reshape(b, k, d).permute(0, 2, 1), idx.reshape(b, k), cb_term, commit, resets


class VQVAE(nn.Module):
    def __init__(self, c: VQVAEConfig):
        super().__init__()
        self.config = c
        self.encoder = Encoder(c)
        self.quantizer = Quantizer(c)
        self.decoder = Decoder(c)

    @property
    def downsample(self) -> int:
        return 2 ** self.config.downsample_stages

    def context_codes(self) -> int:
        return int(math.ceil(self.decoder.left_reach_codes() - 1e-9))

    def encode(self, motion):  # [B, T, D] -> [B, T/8] int64
        z = self.encoder(motion.transpose(1, 2))
        b, d, k = z.shape
        return self.quantizer.codes(z.permute(0, 2, 1).reshape(-1, d)).reshape(b, k)

    def decode(self, codes):  # [B, K] int64 -> [B, 8K, D]
        q = self.quantizer.embed(codes).transpose(1, 2)
        return self.decoder(q).transpose(1, 2)

    def forward(self, motion):
        """motion [B, T, D] (T a multiple of 8) -> (recon [B, T, D], idx, loss terms dict)."""
        z = self.encoder(motion.transpose(1, 2))
        q, idx, cb_term, commit, resets = self.quantizer(z)
        recon = self.decoder(q).transpose(1, 2)
        return recon, idx, {"codebook": cb_term, "commit": commit, "resets": resets}

    def loss(self, motion):
        c = self.config
        recon, idx, t = self(motion)
        rec = F.l1_loss(recon, motion)
        vel = F.l1_loss(recon[:, 1:] - recon[:, :-1], motion[:, 1:] - motion[:, :-1])
        acc = F.l1_loss(recon[:, 2:] - 2 * recon[:, 1:-1] + recon[:, :-2],
                        motion[:, 2:] - 2 * motion[:, 1:-1] + motion[:, :-2])
        total = rec + c.alpha_vel * vel + c.alpha_acc * acc + c.beta * t["commit"]
        if c.codebook == "loss":
            total = total + t["codebook"]
        terms = {"loss": total, "rec": rec, "vel": vel, "acc": acc, "codebook": t["codebook"],
                 "commit": t["commit"]}
        return total, terms, idx, t["resets"]


class EncoderExport(nn.Module):
    """ONNX graph `motion` [1, T, 135] -> `codes` [1, T/8] (int64)."""

    def __init__(self, m: VQVAE):
        super().__init__()
        self.m = m

    def forward(self, motion):
        return self.m.encode(motion)


class DecoderExport(nn.Module):
    """ONNX graph `codes` [1, K] (int64) -> `motion` [1, 8K, 135]."""

    def __init__(self, m: VQVAE):
        super().__init__()
        self.m = m

    def forward(self, codes):
        return self.m.decode(codes)


def perplexity(idx, k: int) -> tuple[float, int]:
    """(perplexity exp(H) of the code histogram, number of codes used)."""
    counts = torch.bincount(torch.as_tensor(idx).reshape(-1), minlength=k).double()
    p = counts / counts.sum().clamp(min=1)
    h = -(p[p > 0] * p[p > 0].log()).sum()
    return float(h.exp()), int((counts > 0).sum())
