"""The ego-conditioned occupancy U-Net of HYPE ("Ego-Conditioned Occupancy Prediction"), in plain PyTorch.
It is the reference for hype's C++ inference (include/hype/nn/unet.hpp), which loads the
state_dict() of this module from a safetensors file (tools/nn/safetensors_io.py).

Tensors (batch B, grid H x W, the layout of hype::raster_tensor):
    X  [B, in_channels, H, W]   pose history and static world, X = [P | S] (26 channels by default)
    E  [B, ego_channels, H, W]  the ego proposal, one binary grid per future step (30 by default)
    Y  [B, out_channels, H, W]  occupancy probabilities of future steps 1 .. out_channels (30 by default)

Architecture (depth = len(widths), level l runs at (H / f) / 2^l x (W / f) / 2^l, f = downsample):
    X' = max_pool(X, f)                             (f = 1: X itself)
    encoder, l = 0 .. depth-1:  F_l = down[l](l == 0 ? X' : max_pool(F_{l-1}, 2))
    decoder, l = depth-2 .. 0:  G_l = dec[l](cat[up[l](G_{l+1}), F_l, E_l])   with G_{depth-1} = F_{depth-1}
                                E_l = max_pool(E, f * 2^l), left out of the cat when not conditioned
    Y' = sigmoid(head(G_0))                         [B, out, H / f, W / f]
    Y  = nearest upsampling of Y' by f: every coarse cell fills its f x f block of grid cells
where down[l] and dec[l] are double convolutions (Conv2d 3x3, padding 1, + ReLU, twice), up[l] is
ConvTranspose2d(widths[l+1], widths[l], 2, stride=2) and head is Conv2d(widths[0], out, 1). Grid sizes
must be divisible by f * 2^(depth-1).

Parameter names (state_dict keys), with l the level:
    down.<l>.0.weight [w_l, c_in, 3, 3]  down.<l>.0.bias [w_l]   (c_in = in_channels for l = 0, else w_{l-1})
    down.<l>.2.weight [w_l, w_l, 3, 3]   down.<l>.2.bias [w_l]
    up.<l>.weight     [w_{l+1}, w_l, 2, 2]  up.<l>.bias [w_l]      l = 0 .. depth-2
    dec.<l>.0.weight  [w_l, 2 w_l + e, 3, 3]  dec.<l>.0.bias [w_l] (e = ego_channels, or 0 unconditioned;
    dec.<l>.2.weight  [w_l, w_l, 3, 3]   dec.<l>.2.bias [w_l]      input channels in the order up, skip, E)
    head.weight       [out, w_0, 1, 1]   head.bias [out]

The paper's M1 ablation is conditioned=False (a plain U-Net that ignores E).

prior=True (an extension of hype, not the paper's network): the network corrects a prior occupancy
P [B, out, H, W] (hype's constant-velocity occupancy, hype::unet_prior_config), given with X and E. The
head predicts the log odds ratio of the occupancy to the prior's:
    logits' = head(G_0) + logit(clamp(max_pool(P, f), PRIOR_EPS, 1 - PRIOR_EPS))
    Y'      = sigmoid(logits')                                  (the coarse output, [B, out, H / f, W / f])
    Y       = sigmoid(up(head(G_0)) + logit(clamp(P, PRIOR_EPS, 1 - PRIOR_EPS)))
with up the nearest upsampling by f, and no more parameters. At the grid's resolution the prior keeps
its own detail; max-pooling Y by f gives Y' exactly, since the sigmoid and the logit are increasing.
raise_only=True (with prior=True; metadata prior_correction = raise_only, hype::prior_correction) floors
head(G_0) at 0 in both formulas: the network may add probability to the prior, never take it away, and is
trained that way (hype's planner can also floor a network trained without it, at planning time only).
"""
from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

PRIOR_EPS = 1e-3  # the prior's probabilities are clamped to [PRIOR_EPS, 1 - PRIOR_EPS] before the logit


def prior_logit(p: torch.Tensor) -> torch.Tensor:
    p = p.clamp(PRIOR_EPS, 1.0 - PRIOR_EPS)
    return torch.log(p) - torch.log1p(-p)


class DoubleConv(nn.Sequential):
    """Conv2d 3x3 (padding 1) + ReLU, twice; children 0 .. 3 (the weights are 0 and 2)."""

    def __init__(self, cin: int, cout: int):
        super().__init__(nn.Conv2d(cin, cout, 3, padding=1), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, padding=1), nn.ReLU(inplace=True))


class EgoUNet(nn.Module):
    def __init__(self, in_channels: int = 26, ego_channels: int = 30, out_channels: int = 30,
                 widths: tuple[int, ...] = (16, 32, 64, 128), conditioned: bool = True, downsample: int = 1,
                 prior: bool = False, raise_only: bool = False):
        super().__init__()
        if raise_only and not prior:
            raise ValueError("EgoUNet: raise_only needs prior=True")
        if len(widths) < 2:
            raise ValueError("EgoUNet: needs at least two levels")
        if downsample not in (1, 2, 4):
            raise ValueError("EgoUNet: downsample must be 1, 2 or 4")
        self.in_channels, self.ego_channels, self.out_channels = in_channels, ego_channels, out_channels
        self.widths, self.conditioned, self.downsample, self.prior = tuple(widths), conditioned, downsample, prior
        self.raise_only = raise_only
        depth = len(widths)
        e = ego_channels if conditioned else 0
        self.down = nn.ModuleList(DoubleConv(in_channels if l == 0 else widths[l - 1], widths[l]) for l in range(depth))
        self.up = nn.ModuleList(nn.ConvTranspose2d(widths[l + 1], widths[l], 2, stride=2) for l in range(depth - 1))
        self.dec = nn.ModuleList(DoubleConv(2 * widths[l] + e, widths[l]) for l in range(depth - 1))
        self.head = nn.Conv2d(widths[0], out_channels, 1)

    @property
    def depth(self) -> int:
        return len(self.widths)

    def config(self) -> dict:
        """The configuration as strings (written as safetensors metadata by the exporters)."""
        return {"in_channels": str(self.in_channels), "ego_channels": str(self.ego_channels),
                "out_channels": str(self.out_channels), "widths": ",".join(str(w) for w in self.widths),
                "conditioned": "1" if self.conditioned else "0", "downsample": str(self.downsample),
                **({"prior": "constant-velocity"} if self.prior else {}),
                **({"prior_correction": "raise_only"} if self.raise_only else {})}

    def _check(self, t: torch.Tensor, channels: int, what: str) -> None:
        m = self.downsample * 2 ** (self.depth - 1)
        if t.dim() != 4 or t.shape[1] != channels or t.shape[2] % m or t.shape[3] % m:
            raise ValueError(f"EgoUNet: {what} is {list(t.shape)}, expected [B, {channels}, H, W] with H and W "
                             f"divisible by {m}")

    def encode(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The proposal-independent part: encoder features F_0 .. F_{depth-1} (computed once per cycle)."""
        self._check(x, self.in_channels, "X")
        if self.downsample > 1:
            x = F.max_pool2d(x, self.downsample)
        feats = []
        for l, block in enumerate(self.down):
            x = block(x if l == 0 else F.max_pool2d(x, 2))
            feats.append(x)
        return feats

    def decode_coarse(self, feats: list[torch.Tensor], e: torch.Tensor | None, prior: torch.Tensor | None = None) -> torch.Tensor:
        """The per-proposal part at the network's resolution: probabilities [B, out, H / f, W / f]."""
        return torch.sigmoid(self.decode_logits(feats, e, prior))

    def _prior_term(self, prior: torch.Tensor | None, pool: int) -> torch.Tensor:
        if prior is None:
            raise ValueError("EgoUNet: a prior network needs the prior occupancy P")
        self._check(prior, self.out_channels, "P")
        if pool > 1:
            prior = F.max_pool2d(prior, pool)
        return prior_logit(prior)

    def decode_logits(self, feats: list[torch.Tensor], e: torch.Tensor | None, prior: torch.Tensor | None = None) -> torch.Tensor:
        """decode_coarse before its sigmoid: the logits a BCE-with-logits loss trains."""
        h = self.head_logits(feats, e)
        return self._correction(h) + self._prior_term(prior, self.downsample) if self.prior else h

    def _correction(self, h: torch.Tensor) -> torch.Tensor:
        return h.clamp(min=0.0) if self.raise_only else h

    def head_logits(self, feats: list[torch.Tensor], e: torch.Tensor | None) -> torch.Tensor:
        """head(G_0): the decoder's logits before any prior term, [B, out, H / f, W / f]."""
        if self.conditioned:
            if e is None:
                raise ValueError("EgoUNet: a conditioned network needs the ego proposal E")
            self._check(e, self.ego_channels, "E")
            if self.downsample > 1:
                e = F.max_pool2d(e, self.downsample)
        g = feats[-1]
        for l in range(self.depth - 2, -1, -1):
            parts = [self.up[l](g), feats[l]]
            if self.conditioned:
                parts.append(e if l == 0 else F.max_pool2d(e, 2 ** l))
            g = self.dec[l](torch.cat(parts, dim=1))
        return self.head(g)

    def decode(self, feats: list[torch.Tensor], e: torch.Tensor | None, prior: torch.Tensor | None = None) -> torch.Tensor:
        """The per-proposal part: probabilities [B, out, H, W] at the grid's resolution."""
        if self.prior:
            h = self.head_logits(feats, e)
            if self.downsample > 1:
                h = F.interpolate(h, scale_factor=self.downsample, mode="nearest")
            return torch.sigmoid(self._correction(h) + self._prior_term(prior, 1))
        y = self.decode_coarse(feats, e)
        if self.downsample > 1:
            y = F.interpolate(y, scale_factor=self.downsample, mode="nearest")
        return y

    def forward(self, x: torch.Tensor, e: torch.Tensor | None = None, prior: torch.Tensor | None = None) -> torch.Tensor:
        return self.decode(self.encode(x), e, prior)
