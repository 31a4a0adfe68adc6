"""The periodic autoencoder (paper §3.3, Fig. 4, Eq. 5–11; after DeepPhase, Starke et al. 2022).

Input: raw rotational velocity over a `window`-frame window (240 frames, 4 s at 60 fps),
normalised inside the network with the training set's per-dimension mean and std (stored as
buffers, std clipped below at 0.01, so the exported graph takes raw velocity).

- Encoder E_p (Eq. 5): Conv1d(135 → hidden, k) + LayerNorm over time + ELU + Conv1d(hidden → M, k),
  "same" padding, M = 8 latent curves L.
- Periodic parameters (Eq. 6): the real DFT of each latent curve, c = DFT(L), K = ⌊T/2⌋ bins,
  power p_j = 2/T·|c_j|², A = sqrt(2/T·Σ_{j≥1} p_j), F = Σ_{j≥1} f_j p_j / Σ_{j≥1} p_j with
  f_j = j/N Hz (N = window seconds), B = Re c_0 / T.
  The DFT is a matmul with fixed cos/sin bases (buffers [T, K+1]) instead of torch.fft.rfft: the
  same numbers (it *is* the DFT, differentiable), and the ONNX graph then has no FFT operator
  (ONNX's DFT op is not supported by the legacy exporter nor by every runtime build).
- Phase shift (Eq. 7): per channel a fully connected layer L_i (T values) → (s_x, s_y),
  S = atan2(s_y, s_x) / 2π (in turns, in (−0.5, 0.5]).
- Decoder (Eq. 8–9): L̂ = A·sin(2π(F·𝒯 − S)) + B over the centred time grid 𝒯 = linspace(−N/2, N/2, T)
  seconds, then Conv1d(M → hidden, k) + LayerNorm + ELU + Conv1d(hidden → 135, k).
- Loss (Eq. 10): mean squared error between the normalised input and its reconstruction.
- Phase manifold (Eq. 11) for the window's centre frame: [A_i sin 2πS_i]_i ++ [A_i cos 2πS_i]_i.

DeepPhase convolves with a kernel as long as its window (61 frames at 30 fps, 2 s). Here the
window is 240 frames; a 240-tap kernel is even (no centred "same" padding) and about 4× the
compute, so the kernel is a setting: 61 frames (about 1 s) in the `paper` configuration, 15
(0.25 s) in `small`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import torch
import torch.nn as nn
import torch.nn.functional as F

FRAME_DIM = 135


@dataclass
class PhaseConfig:
    name: str = "paper"
    input_dim: int = FRAME_DIM
    window: int = 240
    channels: int = 8
    hidden: int = 45               # DeepPhase: input_dim / 3
    kernel: int = 61
    fps: int = 60
    # training
    batch: int = 128
    lr: float = 1e-4
    weight_decay: float = 1e-4
    epochs: int = 100
    windows_per_epoch: int = 0     # 0: one window per training frame (every valid start)
    window_stride: int = 1         # stride between candidate window starts
    val_fraction: float = 0.1
    val_windows: int = 2048        # evenly spaced held-out windows used for the validation loss

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "PhaseConfig":
        known = PhaseConfig.__dataclass_fields__
        return PhaseConfig(**{k: v for k, v in d.items() if k in known})


CONFIGS = {
    "paper": PhaseConfig(name="paper"),
    "small": PhaseConfig(name="small", hidden=32, kernel=15, batch=32, lr=1e-3, epochs=20,
                         windows_per_epoch=4096, val_windows=1024),
    "tiny": PhaseConfig(name="tiny", window=240, hidden=8, kernel=9, batch=8, lr=1e-3, epochs=1,
                        windows_per_epoch=32, val_windows=16),
}


def get_config(name: str, **overrides) -> PhaseConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown phase config {name!r}; one of {sorted(CONFIGS)}")
    return replace(CONFIGS[name], **{k: v for k, v in overrides.items() if v is not None})


class TimeNorm(nn.Module):
    """LayerNorm over the time axis with per-time scale and bias (DeepPhase's LN_v2)."""

    def __init__(self, length: int, eps: float = 1e-5):
        super().__init__()
        self.alpha = nn.Parameter(torch.ones(1, 1, length))
        self.beta = nn.Parameter(torch.zeros(1, 1, length))
        self.eps = eps

    def forward(self, x):
        mean = x.mean(dim=-1, keepdim=True)
        var = ((x - mean) ** 2).mean(dim=-1, keepdim=True)
        return (x - mean) / torch.sqrt(var + self.eps) * self.alpha + self.beta


class PhaseAutoencoder(nn.Module):
    def __init__(self, c: PhaseConfig, mean=None, std=None):
        super().__init__()
        if c.kernel % 2 != 1:
            raise ValueError("phase kernel must be odd")
        self.config = c
        T, M, H, k = c.window, c.channels, c.hidden, c.kernel
        self.register_buffer("in_mean", torch.zeros(c.input_dim) if mean is None else torch.as_tensor(mean, dtype=torch.float32).clone())
        self.register_buffer("in_std", torch.ones(c.input_dim) if std is None else torch.as_tensor(std, dtype=torch.float32).clamp(min=0.01).clone())
        self.conv1 = nn.Conv1d(c.input_dim, H, k, padding=k // 2)
        self.norm1 = TimeNorm(T)
        self.conv2 = nn.Conv1d(H, M, k, padding=k // 2)
        self.fc_weight = nn.Parameter(torch.empty(M, T, 2))
        self.fc_bias = nn.Parameter(torch.zeros(M, 1, 2))
        bound = 1.0 / math.sqrt(T)
        nn.init.uniform_(self.fc_weight, -bound, bound)
        nn.init.uniform_(self.fc_bias, -bound, bound)
        self.deconv1 = nn.Conv1d(M, H, k, padding=k // 2)
        self.denorm1 = TimeNorm(T)
        self.deconv2 = nn.Conv1d(H, c.input_dim, k, padding=k // 2)
        K = T // 2
        seconds = T / c.fps
        t = torch.arange(T, dtype=torch.float64)[:, None]
        j = torch.arange(K + 1, dtype=torch.float64)[None, :]
        ang = 2 * math.pi * t * j / T
        self.register_buffer("dft_cos", torch.cos(ang).float())    # [T, K+1]
        self.register_buffer("dft_sin", -torch.sin(ang).float())   # imaginary part of rfft
        self.register_buffer("freqs", (torch.arange(1, K + 1, dtype=torch.float32) / seconds))  # Hz
        self.register_buffer("tgrid", torch.linspace(-seconds / 2, seconds / 2, T))

    def set_normalisation(self, mean, std):
        self.in_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.in_std.copy_(torch.as_tensor(std, dtype=torch.float32).clamp(min=0.01))

    def normalise(self, velocity):  # [B, T, D] -> [B, D, T]
        return ((velocity - self.in_mean) / self.in_std).transpose(1, 2)

    def latent(self, x):  # [B, D, T] normalised -> L [B, M, T]
        return self.conv2(F.elu(self.norm1(self.conv1(x))))

    def periodic(self, L):
        """L [B, M, T] -> amplitude, frequency, offset, shift, each [B, M]."""
        T = self.config.window
        re = L @ self.dft_cos            # [B, M, K+1]
        im = L @ self.dft_sin
        power = (re[..., 1:] ** 2 + im[..., 1:] ** 2) * (2.0 / T)
        psum = power.sum(-1)
        amp = torch.sqrt((2.0 / T) * psum + 1e-12)
        freq = (power * self.freqs).sum(-1) / (psum + 1e-8)
        offset = re[..., 0] / T
        v = torch.matmul(L.transpose(0, 1), self.fc_weight) + self.fc_bias  # [M, B, 2]
        shift = torch.atan2(v[..., 1], v[..., 0]).transpose(0, 1) / (2 * math.pi)
        return amp, freq, offset, shift

    def forward(self, velocity):
        """velocity [B, T, D] raw -> (reconstruction [B, D, T], target [B, D, T], params dict)."""
        x = self.normalise(velocity)
        L = self.latent(x)
        amp, freq, offset, shift = self.periodic(L)
        a, f, b, s = (p[..., None] for p in (amp, freq, offset, shift))
        Lhat = a * torch.sin(2 * math.pi * (f * self.tgrid - s)) + b
        y = self.deconv2(F.elu(self.denorm1(self.deconv1(Lhat))))
        return y, x, {"amplitude": amp, "frequency": freq, "offset": offset, "shift": shift,
                      "latent": L, "signal": Lhat}

    def loss(self, velocity):
        y, x, p = self(velocity)
        return F.mse_loss(y, x), p

    def encode(self, velocity):
        """velocity [B, T, D] -> manifold [B, 2M], amplitude, frequency, offset, shift [B, M]."""
        L = self.latent(self.normalise(velocity))
        amp, freq, offset, shift = self.periodic(L)
        ang = 2 * math.pi * shift
        manifold = torch.cat([amp * torch.sin(ang), amp * torch.cos(ang)], dim=-1)
        return manifold, amp, freq, offset, shift


class PhaseEncoderExport(nn.Module):
    """ONNX graph `velocity` [B, 240, 135] -> manifold [B, 16], amplitude, frequency, offset, shift [B, 8]."""

    def __init__(self, m: PhaseAutoencoder):
        super().__init__()
        self.m = m

    def forward(self, velocity):
        return self.m.encode(velocity)
