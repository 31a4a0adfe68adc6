"""fairseq's vq-wav2vec network (`fairseq/models/wav2vec/wav2vec.py`: ConvFeatureExtractionModel,
ConvAggegator, Wav2VecPredictionsModel, and `fairseq/modules/gumbel_vector_quantizer.py`)
re-implemented in torch with fairseq's module structure and parameter names, so that a
checkpoint's `model` state dict loads with `strict=True`. Only inference is implemented (no
Gumbel sampling, no contrastive loss). Used by `vq_wav2vec.py` (the exporter).
"""

from __future__ import annotations

import argparse
import ast
import math
from typing import Any, Mapping

import torch
import torch.nn as nn
import torch.nn.functional as F



# fairseq's Wav2VecConfig defaults (the fields that shape parameters or the forward pass).
DEFAULTS: dict[str, Any] = {
    "prediction_steps": 12,
    "conv_feature_layers": "[(512, 10, 5), (512, 8, 4), (512, 4, 2), (512, 4, 2), (512, 4, 2), "
                           "(512, 1, 1), (512, 1, 1), (512, 1, 1)]",
    "conv_aggregator_layers": "[(512, 2, 1), (512, 3, 1), (512, 4, 1), (512, 5, 1), (512, 6, 1), "
                              "(512, 7, 1), (512, 8, 1), (512, 9, 1), (512, 10, 1), (512, 11, 1), "
                              "(512, 12, 1), (512, 13, 1)]",
    "aggregator": "cnn", "gru_dim": 512, "no_conv_bias": False, "agg_zero_pad": False,
    "skip_connections_feat": False, "skip_connections_agg": True, "residual_scale": 0.5,
    "log_compression": True, "project_features": "none", "non_affine_group_norm": False,
    "activation": "relu", "vq_type": "none", "vq_vars": 320, "vq_groups": 2, "vq_dim": 0,
    "vq_depth": 1, "combine_groups": False,
}
# The vq-wav2vec (Gumbel) recipe of fairseq's examples/wav2vec README.
VQ_WAV2VEC_GUMBEL = dict(DEFAULTS, activation="gelu", vq_type="gumbel", vq_groups=2, vq_depth=2,
                         combine_groups=True, vq_vars=320, skip_connections_agg=True,
                         residual_scale=0.5)


def _layers(spec) -> list[tuple[int, int, int]]:
    v = ast.literal_eval(spec) if isinstance(spec, str) else spec
    return [tuple(int(a) for a in t) for t in v]


def config_from_checkpoint(ckpt: Mapping[str, Any]) -> dict[str, Any]:
    src = None
    if ckpt.get("args") is not None:
        a = ckpt["args"]
        src = vars(a) if isinstance(a, argparse.Namespace) else dict(a)
    elif ckpt.get("cfg") is not None:
        c = ckpt["cfg"]
        src = dict(c["model"] if "model" in c else c)
    if src is None:
        raise ValueError("checkpoint has neither `args` nor `cfg`: not a fairseq checkpoint")
    cfg = dict(DEFAULTS)
    cfg.update({k: v for k, v in src.items() if k in DEFAULTS and v is not None})
    arch = src.get("arch", src.get("_name", "wav2vec"))
    if arch not in ("wav2vec", None):
        raise ValueError(f"checkpoint arch {arch!r}: this exporter handles fairseq `wav2vec` "
                         "(vq-wav2vec) models, not wav2vec 2.0")
    return cfg


# --- fairseq modules (same structure and parameter names) ----------------------------------

class Fp32GroupNorm(nn.GroupNorm):
    def forward(self, input):
        out = F.group_norm(input.float(), self.num_groups,
                           self.weight.float() if self.weight is not None else None,
                           self.bias.float() if self.bias is not None else None, self.eps)
        return out.type_as(input)


class TransposeLast(nn.Module):
    def __init__(self, deconstruct_idx=None):
        super().__init__()
        self.deconstruct_idx = deconstruct_idx

    def forward(self, x):
        if self.deconstruct_idx is not None:
            x = x[self.deconstruct_idx]
        return x.transpose(-2, -1)


def norm_block(is_layer_norm, dim, affine=True):
    if is_layer_norm:
        raise NotImplementedError("layer norm blocks are not used by wav2vec")
    return Fp32GroupNorm(1, dim, affine=affine)


class ConvFeatureExtractionModel(nn.Module):
    def __init__(self, conv_layers, dropout, log_compression, skip_connections, residual_scale,
                 non_affine_group_norm, activation):
        super().__init__()

        def block(n_in, n_out, k, stride):
            return nn.Sequential(nn.Conv1d(n_in, n_out, k, stride=stride, bias=False),
                                 nn.Dropout(p=dropout),
                                 norm_block(False, n_out, affine=not non_affine_group_norm),
                                 activation)

        in_d = 1
        self.conv_layers = nn.ModuleList()
        for dim, k, stride in conv_layers:
            self.conv_layers.append(block(in_d, dim, k, stride))
            in_d = dim
        self.log_compression = log_compression
        self.skip_connections = skip_connections
        self.residual_scale = math.sqrt(residual_scale)

    def forward(self, x):
        x = x.unsqueeze(1)  # B x T -> B x 1 x T
        for conv in self.conv_layers:
            residual = x
            x = conv(x)
            if self.skip_connections and x.size(1) == residual.size(1):
                tsz = x.size(2)
                r_tsz = residual.size(2)
                residual = residual[..., :: r_tsz // tsz][..., :tsz]
                x = (x + residual) * self.residual_scale
        if self.log_compression:
            x = (x.abs() + 1).log()
        return x


class ZeroPad1d(nn.Module):
    def __init__(self, pad_left, pad_right):
        super().__init__()
        self.pad_left, self.pad_right = pad_left, pad_right

    def forward(self, x):
        return F.pad(x, (self.pad_left, self.pad_right))


class ConvAggegator(nn.Module):  # fairseq's spelling
    def __init__(self, conv_layers, embed, dropout, skip_connections, residual_scale,
                 non_affine_group_norm, conv_bias, zero_pad, activation):
        super().__init__()

        def block(n_in, n_out, k, stride):
            ka = k // 2
            kb = ka - 1 if k % 2 == 0 else ka
            pad = ZeroPad1d(ka + kb, 0) if zero_pad else nn.ReplicationPad1d((ka + kb, 0))
            return nn.Sequential(pad, nn.Conv1d(n_in, n_out, k, stride=stride, bias=conv_bias),
                                 nn.Dropout(p=dropout),
                                 norm_block(False, n_out, affine=not non_affine_group_norm),
                                 activation)

        in_d = embed
        self.conv_layers = nn.ModuleList()
        self.residual_proj = nn.ModuleList()
        for dim, k, stride in conv_layers:
            if in_d != dim and skip_connections:
                self.residual_proj.append(nn.Conv1d(in_d, dim, 1, bias=False))
            else:
                self.residual_proj.append(None)
            self.conv_layers.append(block(in_d, dim, k, stride))
            in_d = dim
        self.conv_layers = nn.Sequential(*self.conv_layers)
        self.skip_connections = skip_connections
        self.residual_scale = math.sqrt(residual_scale)

    def forward(self, x):
        for rproj, conv in zip(self.residual_proj, self.conv_layers):
            residual = x
            x = conv(x)
            if self.skip_connections:
                if rproj is not None:
                    residual = rproj(residual)
                x = (x + residual) * self.residual_scale
        return x


class Wav2VecPredictionsModel(nn.Module):
    """Only its parameters matter here (the contrastive loss is not re-implemented)."""

    def __init__(self, in_dim, out_dim, prediction_steps):
        super().__init__()
        self.project_to_steps = nn.ConvTranspose2d(in_dim, out_dim, (1, prediction_steps))


class GumbelVectorQuantizer(nn.Module):
    def __init__(self, dim, num_vars, groups, combine_groups, vq_dim, activation,
                 weight_proj_depth=1, weight_proj_factor=1):
        super().__init__()
        self.groups, self.combine_groups, self.input_dim = groups, combine_groups, dim
        self.num_vars = num_vars
        assert vq_dim % groups == 0, f"dim {vq_dim} must be divisible by groups {groups}"
        var_dim = vq_dim // groups
        num_groups = groups if not combine_groups else 1
        self.vars = nn.Parameter(torch.FloatTensor(1, num_groups * num_vars, var_dim))
        nn.init.uniform_(self.vars)
        if weight_proj_depth > 1:
            def block(input_dim, output_dim):
                return nn.Sequential(nn.Linear(input_dim, output_dim), activation)

            inner_dim = self.input_dim * weight_proj_factor
            self.weight_proj = nn.Sequential(
                *[block(self.input_dim if i == 0 else inner_dim, inner_dim)
                  for i in range(weight_proj_depth - 1)],
                nn.Linear(inner_dim, groups * num_vars))
        else:
            self.weight_proj = nn.Linear(self.input_dim, groups * num_vars)
            nn.init.normal_(self.weight_proj.weight, mean=0, std=1)
            nn.init.zeros_(self.weight_proj.bias)

    def logits(self, x):
        """x: B x C x T features -> B x T x groups x num_vars logits."""
        bsz, fsz, tsz = x.shape
        x = x.transpose(1, 2).reshape(-1, fsz)
        return self.weight_proj(x).view(bsz, tsz, self.groups, -1)

    def forward_idx(self, x):
        """B x C x T -> B x T x groups indices (fairseq's `targets` in eval mode)."""
        return self.logits(x).argmax(-1)


class Wav2VecModel(nn.Module):
    def __init__(self, cfg: Mapping[str, Any]):
        super().__init__()
        cfg = dict(DEFAULTS, **cfg)
        self.cfg = cfg
        if cfg["activation"] == "relu":
            activation = nn.ReLU()
        elif cfg["activation"] == "gelu":
            activation = nn.GELU()
        else:
            raise ValueError("unknown activation " + str(cfg["activation"]))
        feature_enc_layers = _layers(cfg["conv_feature_layers"])
        self.feature_extractor = ConvFeatureExtractionModel(
            conv_layers=feature_enc_layers, dropout=0.0, log_compression=cfg["log_compression"],
            skip_connections=cfg["skip_connections_feat"], residual_scale=cfg["residual_scale"],
            non_affine_group_norm=cfg["non_affine_group_norm"], activation=activation)
        embed = feature_enc_layers[-1][0]
        if cfg["vq_type"] != "gumbel":
            raise ValueError(f"vq_type {cfg['vq_type']!r}: only the Gumbel vq-wav2vec is supported")
        vq_dim = cfg["vq_dim"] if cfg["vq_dim"] > 0 else embed
        self.vector_quantizer = GumbelVectorQuantizer(
            dim=embed, num_vars=cfg["vq_vars"], groups=cfg["vq_groups"],
            combine_groups=cfg["combine_groups"], vq_dim=vq_dim, activation=activation,
            weight_proj_depth=cfg["vq_depth"], weight_proj_factor=2)

        def make_aggregator():
            if cfg["aggregator"] == "cnn":
                agg_layers = _layers(cfg["conv_aggregator_layers"])
                return ConvAggegator(
                    conv_layers=agg_layers, embed=embed, dropout=0.0,
                    skip_connections=cfg["skip_connections_agg"],
                    residual_scale=cfg["residual_scale"],
                    non_affine_group_norm=cfg["non_affine_group_norm"],
                    conv_bias=not cfg["no_conv_bias"], zero_pad=cfg["agg_zero_pad"],
                    activation=activation), agg_layers[-1][0]
            if cfg["aggregator"] == "gru":
                return nn.Sequential(TransposeLast(),
                                     nn.GRU(input_size=embed, hidden_size=cfg["gru_dim"],
                                            num_layers=1, dropout=0.0),
                                     TransposeLast(deconstruct_idx=0)), cfg["gru_dim"]
            raise ValueError("unknown aggregator type " + str(cfg["aggregator"]))

        self.feature_aggregator, agg_dim = make_aggregator()
        self.wav2vec_predictions = Wav2VecPredictionsModel(agg_dim, embed, cfg["prediction_steps"])
        self.dropout_feats = nn.Dropout(p=0.0)
        self.dropout_agg = nn.Dropout(p=0.0)
        if cfg["project_features"] == "none":
            self.project_features = None
        elif cfg["project_features"] == "same":
            self.project_features = self.feature_aggregator
        else:
            self.project_features, _ = make_aggregator()

    def geometry(self) -> tuple[int, int]:
        """(hop, receptive field) of the feature extractor in samples."""
        hop, rf = 1, 1
        for _, k, s in _layers(self.cfg["conv_feature_layers"]):
            rf += (k - 1) * hop
            hop *= s
        return hop, rf

    def tokens_utterance(self, wave: torch.Tensor) -> torch.Tensor:
        """fairseq's tokens on a whole utterance: [B, N] -> [B, T, groups]."""
        return self.vector_quantizer.forward_idx(self.feature_extractor(wave))
