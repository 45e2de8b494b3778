"""The reference ego proposal network of hype, in plain PyTorch: a HiVT-style vectorized encoder (local
agent-agent interaction per history step, a temporal transformer, agent-lane interaction, global
interaction) with the HYPE paper's route embedding, and a multimodal decoder. The C++ inference code in
include/hype/nn/proposal_net.hpp computes the same function from the same state_dict().

Inputs (one batch of B scenes, padded to N agents and M lane segments; float32 unless noted):
    pos         [B, N, T+1, 2]  agents' positions at the history steps 0..T (T = the current step), in
                                one common scene frame (hype uses the ego frame); agent 0 is the ego
    heading     [B, N, T+1]     their headings (rad) in that frame
    valid       [B, N, T+1]     bool: the agent is observed at that step (the ego must be at step T)
    lanes       [B, M, 4]       lane centerline segments (x0, y0, x1, y1) in the scene frame, in the
                                driving direction
    lane_valid  [B, M]          bool: the segment exists (padding otherwise)
    route       [B, L, 3]       route waypoints (x, y, theta) in the ego's own frame (agent 0's frame:
                                origin at its current position, +x along its current heading)
    ego_step    [B]             with velocity_prior only: the ego's current speed times the step
                                duration (m per step; hype: its logged speed x 0.1 s)
Outputs:
    traj        [B, K, F, 2]    K trajectories of F future positions in agent 0's frame; the decoder
                                predicts per-step displacements and traj is their cumulative sum
    logits      [B, K]          mode logits (softmax gives the proposal scores)

Per-agent frames: agent i's frame has its origin at its current position pos[i, T] and +x along its
current heading heading[i, T]; rot_i(v) = (c v.x + s v.y, -s v.x + c v.y), c = cos, s = sin of that
heading. Displacement step t (t = 0..T-1) runs from history position t to t+1 and is valid when both are.

Architecture (E = embed, H = heads, f = ffn_multiplier):
  1. agent-agent (per history step t, per agent i): query = aa_center(rot_i(d_i,t)) (MLP 2 -> E -> E);
     neighbours j != i with a valid displacement at t and |p_j,t+1 - p_i,t+1| <= radius, embedded by
     aa_neighbor([rot_i(d_j,t), rot_i(p_j,t+1 - p_i,t+1), cos, sin of (heading_j,t+1 - heading_i,T)])
     (MLP 6 -> E -> E); one pre-norm cross-attention block `aa`;
  2. temporal: the T step embeddings (zeroed where the displacement is missing) and a learnable CLS token
     appended last, plus a learnable positional embedding [T+1, E], through temporal_layers
     nn.TransformerEncoderLayer (pre-norm, ReLU, dim_feedforward f E, no causal mask) with the missing
     steps as key padding (the CLS token is never padded, so every query has a key); the CLS output
     through temporal.norm is the agent's history embedding;
  3. agent-lane: query = that embedding, keys = the valid lane segments whose start point lies within
     the radius of the agent's current position, embedded by al_lane([rot_i(end - start),
     rot_i(start - p_i,T)]) (MLP 4 -> E -> E); one cross-attention block `al`; the result is the local
     embedding F_i;
  4. route (when route_embedding): R_e = route_embed(route) (MLP 3 -> E -> E, [L, E]);
     F'_ego = route_fuse([F_0, route_attn(F_0, R_e, R_e)]) (MLP 2E -> E -> E), the paper's equation;
     without it (the paper's M0 ablation) F'_ego = F_0;
  5. global: edges between all present agents i != j, embedded once by global_edge([rot_i(p_j,T - p_i,T),
     cos, sin of (heading_j,T - heading_i,T)]) (MLP 4 -> E -> E); global_layers cross-attention blocks
     in which agent i attends to norm_m(h_j) + edge_ij; agent 0 starts from F'_ego; g = global_norm(h_0);
  6. decoder: G = mode_proj(g) viewed as [K, E]; z_k = [F'_ego, G_k]; traj_head(z_k) (MLP 2E -> E -> 2F)
     gives F displacements (x, y), cumulated into positions; score_head(z_k) (MLP 2E -> E -> 1) the logit.
     With velocity_prior (hype's extension, not the paper's) every displacement's x gains ego_step: a
     zero head predicts constant velocity along the ego's current heading (+x of its frame), and the
     network learns the deviations from it.

A cross-attention block (CrossBlock) is pre-norm: x += MHA(norm_q(x), m, m) with the masked keys
ignored, then x += ffn(norm_ff(x)), ffn = Linear(E, f E), ReLU, Linear(f E, E). A query whose keys are
all masked receives no message (the attention term is 0), without NaN in forward or backward.

MLPs are nn.Sequential(Linear, LayerNorm, ReLU, Linear) (hype::nn::mlp's layout). Run with Debian's
interpreter (/usr/bin/python3); nothing but PyTorch is needed.
"""
from dataclasses import asdict, dataclass

import torch
import torch.nn as nn


@dataclass
class ProposalNetConfig:
    embed: int = 128             # E
    heads: int = 8
    history_steps: int = 10      # T displacement steps (T + 1 history positions)
    future_steps: int = 30       # F
    modes: int = 3               # K
    radius: float = 50.0         # m, local region of the agent-agent and agent-lane interactions
    temporal_layers: int = 4
    global_layers: int = 3
    route_waypoints: int = 20    # L
    route_embedding: bool = True
    ffn_multiplier: int = 4
    velocity_prior: bool = False  # displacements as residuals on the ego's constant velocity (hype's extension)

    def metadata(self) -> dict:
        """The configuration as safetensors metadata (strings), read back by proposal_net_config;
        velocity_prior only when on (files from before it have no such key, and read as off)."""
        out = {}
        for k, v in asdict(self).items():
            if k == "velocity_prior" and not v:
                continue
            out[k] = ("true" if v else "false") if isinstance(v, bool) else repr(v) if isinstance(v, float) else str(v)
        return out


def mlp(*dims: int) -> nn.Sequential:
    """Linear, LayerNorm, ReLU for every hidden layer, a plain Linear last."""
    layers = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i + 2 < len(dims):
            layers += [nn.LayerNorm(dims[i + 1]), nn.ReLU()]
    return nn.Sequential(*layers)


def rotate(v: torch.Tensor, c: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
    """v [..., 2] into the frame of heading (c, s): (c x + s y, -s x + c y)."""
    x, y = v[..., 0], v[..., 1]
    return torch.stack((c * x + s * y, -s * x + c * y), dim=-1)


class CrossBlock(nn.Module):
    def __init__(self, embed: int, heads: int, ffn_multiplier: int, memory_norm: bool = False):
        super().__init__()
        self.norm_q = nn.LayerNorm(embed)
        self.norm_m = nn.LayerNorm(embed) if memory_norm else None
        self.attn = nn.MultiheadAttention(embed, heads)
        self.norm_ff = nn.LayerNorm(embed)
        self.ffn = nn.Sequential(nn.Linear(embed, ffn_multiplier * embed), nn.ReLU(),
                                 nn.Linear(ffn_multiplier * embed, embed))

    def forward(self, x: torch.Tensor, mem: torch.Tensor, ignore: torch.Tensor) -> torch.Tensor:
        """x [R, E] queries, mem [R, S, E] their keys/values, ignore [R, S] (True: not a key)."""
        empty = ignore.all(dim=-1)
        # Rows without any key attend to key 0 (finite, no NaN) and their message is dropped below.
        first = torch.zeros_like(ignore)
        first[:, 0] = True
        safe = ignore & ~(first & empty[:, None])
        kv = mem.transpose(0, 1)
        a, _ = self.attn(self.norm_q(x).unsqueeze(0), kv, kv, key_padding_mask=safe, need_weights=False)
        x = x + a[0].masked_fill(empty[:, None], 0.0)
        return x + self.ffn(self.norm_ff(x))


class TemporalEncoder(nn.Module):
    def __init__(self, cfg: ProposalNetConfig):
        super().__init__()
        E = cfg.embed
        self.cls_token = nn.Parameter(torch.randn(E) * 0.02)
        self.pos_embed = nn.Parameter(torch.randn(cfg.history_steps + 1, E) * 0.02)
        self.layers = nn.ModuleList(
            nn.TransformerEncoderLayer(E, cfg.heads, dim_feedforward=cfg.ffn_multiplier * E, dropout=0.0,
                                       activation="relu", batch_first=True, norm_first=True)
            for _ in range(cfg.temporal_layers))
        self.norm = nn.LayerNorm(E)

    def forward(self, x: torch.Tensor, missing: torch.Tensor) -> torch.Tensor:
        """x [R, T, E] step embeddings, missing [R, T] (True: no displacement) -> [R, E]."""
        R, T, E = x.shape
        x = x.masked_fill(missing[..., None], 0.0)  # finite whatever the inputs of missing steps were
        seq = torch.cat((x, self.cls_token.expand(R, 1, E)), dim=1) + self.pos_embed
        pad = torch.cat((missing, torch.zeros(R, 1, dtype=torch.bool, device=x.device)), dim=1)
        for layer in self.layers:
            seq = layer(seq, src_key_padding_mask=pad)
        return self.norm(seq[:, -1])


class ProposalNet(nn.Module):
    def __init__(self, cfg: ProposalNetConfig):
        super().__init__()
        self.cfg = cfg
        E, H, f = cfg.embed, cfg.heads, cfg.ffn_multiplier
        self.aa_center = mlp(2, E, E)
        self.aa_neighbor = mlp(6, E, E)
        self.aa = CrossBlock(E, H, f)
        self.temporal = TemporalEncoder(cfg)
        self.al_lane = mlp(4, E, E)
        self.al = CrossBlock(E, H, f)
        if cfg.route_embedding:
            self.route_embed = mlp(3, E, E)
            self.route_attn = nn.MultiheadAttention(E, H)
            self.route_fuse = mlp(2 * E, E, E)
        self.global_edge = mlp(4, E, E)
        self.global_layers = nn.ModuleList(CrossBlock(E, H, f, memory_norm=True) for _ in range(cfg.global_layers))
        self.global_norm = nn.LayerNorm(E)
        self.mode_proj = nn.Linear(E, cfg.modes * E)
        self.traj_head = mlp(2 * E, E, 2 * cfg.future_steps)
        self.score_head = mlp(2 * E, E, 1)

    def forward(self, pos, heading, valid, lanes, lane_valid, route, ego_step=None):
        cfg = self.cfg
        if cfg.velocity_prior and ego_step is None:
            raise ValueError("a network with the velocity prior needs ego_step [B]")
        B, N, T1, _ = pos.shape
        T, E, M = T1 - 1, cfg.embed, lanes.shape[1]
        assert T == cfg.history_steps, "pos must hold history_steps + 1 positions per agent"
        r2 = cfg.radius * cfg.radius
        cur = pos[:, :, T]                                   # [B, N, 2]
        th = heading[:, :, T]
        c, s = torch.cos(th), torch.sin(th)                  # [B, N]
        present = valid[:, :, T]                             # [B, N]

        # 1. agent-agent interaction at every history step.
        disp = pos[:, :, 1:] - pos[:, :, :-1]                # [B, N, T, 2]
        dvalid = valid[:, :, 1:] & valid[:, :, :-1]          # [B, N, T]
        center = rotate(disp, c[:, :, None], s[:, :, None])  # [B, N, T, 2]
        p_end = pos[:, :, 1:]                                # [B, N, T, 2]
        pt = p_end.permute(0, 2, 1, 3)                       # [B, T, N(j), 2]
        rel = pt[:, None] - p_end[:, :, :, None]             # [B, N(i), T, N(j), 2]
        dj = disp.permute(0, 2, 1, 3)[:, None]               # [B, 1, T, N(j), 2]
        ci, si = c[:, :, None, None], s[:, :, None, None]
        dth = heading[:, :, 1:].permute(0, 2, 1)[:, None] - th[:, :, None, None]  # [B, N, T, N]
        nbr = torch.cat((rotate(dj.expand(B, N, T, N, 2), ci, si), rotate(rel, ci, si),
                         torch.cos(dth)[..., None], torch.sin(dth)[..., None]), dim=-1)
        eye = torch.eye(N, dtype=torch.bool, device=pos.device)
        near = (rel * rel).sum(-1) <= r2
        ok = dvalid.permute(0, 2, 1)[:, None] & near & ~eye[None, :, None, :]
        x = self.aa(self.aa_center(center).reshape(-1, E), self.aa_neighbor(nbr).reshape(-1, N, E),
                    ~ok.reshape(-1, N))

        # 2. temporal transformer per agent.
        h = self.temporal(x.view(B * N, T, E), ~dvalid.reshape(B * N, T)).view(B, N, E)

        # 3. agent-lane interaction.
        start, end = lanes[..., :2], lanes[..., 2:]
        lrel = start[:, None] - cur[:, :, None]              # [B, N, M, 2]
        ci, si = c[:, :, None], s[:, :, None]
        lane_feat = torch.cat((rotate((end - start)[:, None].expand(B, N, M, 2), ci, si), rotate(lrel, ci, si)), -1)
        lok = lane_valid[:, None] & ((lrel * lrel).sum(-1) <= r2)
        h = self.al(h.reshape(-1, E), self.al_lane(lane_feat).reshape(-1, M, E), ~lok.reshape(-1, M)).view(B, N, E)

        # 4. route embedding of the ego.
        ego = h[:, 0]
        if cfg.route_embedding:
            re = self.route_embed(route).transpose(0, 1)     # [L, B, E]
            a, _ = self.route_attn(ego[None], re, re, need_weights=False)
            ego = self.route_fuse(torch.cat((ego, a[0]), dim=-1))
        h = torch.cat((ego[:, None], h[:, 1:]), dim=1)

        # 5. global interaction among the present agents.
        grel = cur[:, None] - cur[:, :, None]                # [B, N(i), N(j), 2]: p_j - p_i
        gth = th[:, None] - th[:, :, None]
        edge_feat = torch.cat((rotate(grel, ci, si), torch.cos(gth)[..., None], torch.sin(gth)[..., None]), -1)
        edge = self.global_edge(edge_feat)                   # [B, N, N, E]
        gok = (present[:, None] & ~eye[None]).reshape(-1, N)
        for layer in self.global_layers:
            mem = layer.norm_m(h)[:, None] + edge
            h = layer(h.reshape(-1, E), mem.reshape(-1, N, E), ~gok).view(B, N, E)
        g = self.global_norm(h[:, 0])

        # 6. multimodal decoder.
        K, F = cfg.modes, cfg.future_steps
        z = torch.cat((ego[:, None].expand(B, K, E), self.mode_proj(g).view(B, K, E)), dim=-1)
        disp = self.traj_head(z).view(B, K, F, 2)
        if cfg.velocity_prior:
            disp = disp + torch.stack((ego_step, torch.zeros_like(ego_step)), dim=-1)[:, None, None]
        traj = disp.cumsum(dim=2)
        logits = self.score_head(z)[..., 0]
        return traj, logits


def init_for_tests(net: ProposalNet, generator: torch.Generator) -> None:
    """Random weights for parity fixtures: LayerNorm scales around 1 and shifts around 0, every other
    parameter normal with standard deviation 1 / sqrt(fan-in), so no layer is an identity by accident."""
    with torch.no_grad():
        norms = {id(p) for m in net.modules() if isinstance(m, nn.LayerNorm) for p in m.parameters()}
        for name, p in net.named_parameters():
            noise = torch.randn(p.shape, generator=generator)
            if id(p) in norms:
                p.copy_((1.0 if name.endswith("weight") else 0.0) + 0.2 * noise)
            else:
                fan_in = p.shape[-1] if p.dim() > 1 else p.shape[0]
                p.copy_(noise / float(fan_in) ** 0.5)
