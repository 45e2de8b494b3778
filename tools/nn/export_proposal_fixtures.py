"""Exports the parity fixtures of the proposal network and of the transformer encoder layer:

    tests/data/nn/proposal_route.safetensors      weights of a reduced configuration with the route
                                                  embedding (E = 16, 2 heads, 2 + 2 layers, L = 8, K = 3);
                                                  the configuration is in the metadata
    tests/data/nn/proposal_route_io.safetensors   two input cases ("a.": 7 agents, among them a short
                                                  history, a gap, one far away, one gone before the current
                                                  step, one crossing the radius; 12 lane segments, some
                                                  padded or out of radius. "b.": the ego alone, no lane in
                                                  reach) with PyTorch's outputs ("<case>.traj", ".logits")
    tests/data/nn/proposal_noroute*.safetensors   the same without the route embedding (the paper's M0),
                                                  4 heads, 1 + 1 layers, ffn_multiplier 2
    tests/data/nn/transformer_layers.safetensors  nn.TransformerEncoderLayer, post-norm ReLU ("post.") and
                                                  pre-norm GELU ("pre."), with key padding masks

Random weights (proposal_net.init_for_tests), random inputs, fixed seeds. Run with Debian's interpreter:

    /usr/bin/python3 tools/nn/export_proposal_fixtures.py [tests/data/nn]
"""
import math
import os
import sys

import torch
import torch.nn as nn

from proposal_net import ProposalNet, ProposalNetConfig, init_for_tests
from safetensors_io import save, save_module


def case_a(cfg: ProposalNetConfig, g: torch.Generator) -> dict:
    T, L = cfg.history_steps, cfg.route_waypoints
    N, M = 7, 12
    t = torch.arange(T + 1, dtype=torch.float32)
    # (start x, start y, heading, speed, yaw rate): positions at the current step T.
    spec = [
        (12.0, -5.0, 0.7, 8.0, 0.05),     # 0 the ego (not at the origin: the net works in any frame)
        (20.0, 3.0, 0.6, 6.0, -0.02),     # 1 a neighbour
        (5.0, -15.0, 2.0, 3.0, 0.1),      # 2 a short history
        (230.0, 180.0, -1.0, 10.0, 0.0),  # 3 far from everybody
        (0.0, 2.0, 0.4, 5.0, 0.0),        # 4 gone before the current step
        (30.0, -20.0, 3.0, 4.0, 0.2),     # 5 a gap in its history
        (-20.0, -38.0, 0.0, 25.0, 0.0),   # 6 enters the ego's radius during the history
    ]
    pos = torch.zeros(N, T + 1, 2)
    heading = torch.zeros(N, T + 1)
    for i, (x, y, h, v, w) in enumerate(spec):
        back = (T - t) * 0.1                                  # seconds before the current step
        hh = h - w * back
        pos[i, :, 0] = x - v * back * math.cos(h) + 0.1 * torch.randn(T + 1, generator=g)
        pos[i, :, 1] = y - v * back * math.sin(h) + 0.1 * torch.randn(T + 1, generator=g)
        heading[i] = hh
    valid = torch.ones(N, T + 1, dtype=torch.bool)
    valid[2, : T - 4] = False
    valid[4, 6:] = False
    valid[5, 3:5] = False
    lanes = torch.zeros(M, 4)
    for m in range(M):
        x0 = -40.0 + 9.0 * m + 2.0 * torch.randn((), generator=g).item()
        y0 = -10.0 + 4.0 * (m % 4) + torch.randn((), generator=g).item()
        a = 0.6 + 0.3 * torch.randn((), generator=g).item()
        lanes[m] = torch.tensor([x0, y0, x0 + 4.0 * math.cos(a), y0 + 4.0 * math.sin(a)])
    lanes[10] += torch.tensor([300.0, 0.0, 300.0, 0.0])     # out of everybody's radius
    lane_valid = torch.ones(M, dtype=torch.bool)
    lane_valid[3] = False
    lane_valid[11] = False
    route = torch.zeros(L, 3)
    for k in range(L):
        route[k] = torch.tensor([3.0 * k, 0.02 * (3.0 * k) ** 2, math.atan(0.04 * 3.0 * k)])
    return dict(pos=pos, heading=heading, valid=valid, lanes=lanes, lane_valid=lane_valid, route=route)


def case_b(cfg: ProposalNetConfig, g: torch.Generator) -> dict:
    T, L = cfg.history_steps, cfg.route_waypoints
    t = torch.arange(T + 1, dtype=torch.float32)
    pos = torch.zeros(1, T + 1, 2)
    pos[0, :, 0] = -(T - t) * 0.5
    heading = torch.zeros(1, T + 1) + 0.01 * torch.randn(1, T + 1, generator=g)
    valid = torch.ones(1, T + 1, dtype=torch.bool)
    lanes = torch.tensor([[100.0, 0.0, 104.0, 0.0], [0.0, 0.0, 4.0, 0.0], [-80.0, 5.0, -76.0, 5.0]])
    lane_valid = torch.tensor([True, False, True])
    route = torch.stack((torch.arange(L) * 2.0, torch.zeros(L), torch.zeros(L)), dim=1)
    return dict(pos=pos, heading=heading, valid=valid, lanes=lanes, lane_valid=lane_valid, route=route)


def check_margins(inp: dict, radius: float) -> None:
    """No distance compared with the radius lies within 1 cm of it (float rounding could flip a mask)."""
    pos, valid, lanes = inp["pos"], inp["valid"], inp["lanes"]
    N = pos.shape[0]
    d = (pos[None, :, 1:] - pos[:, None, 1:]).norm(dim=-1)   # [i, j, t]
    ld = (lanes[None, :, :2] - pos[:, None, -1]).norm(dim=-1)
    for dist in (d.flatten(), ld.flatten()):
        assert ((dist - radius).abs() > 1e-2).all(), "a distance is too close to the radius"
    assert N == 1 or valid[0, -1]


def run(net: ProposalNet, inp: dict):
    args = [inp[k][None] for k in ("pos", "heading", "valid", "lanes", "lane_valid", "route")]
    with torch.no_grad():
        traj, logits = net(*args)
    # The same with autograd on (PyTorch's slow path of the transformer layers): the two must agree.
    traj2, logits2 = net(*args)
    assert (traj - traj2).abs().max() < 1e-4 and (logits - logits2).abs().max() < 1e-4
    assert torch.isfinite(traj).all() and torch.isfinite(logits).all()
    return traj[0], logits[0]


def export_proposal(out_dir: str, name: str, cfg: ProposalNetConfig, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    net = ProposalNet(cfg).eval()
    init_for_tests(net, g)
    save_module(net, os.path.join(out_dir, f"{name}.safetensors"), cfg.metadata(),
                generator="tools/nn/export_proposal_fixtures.py", torch=torch.__version__)
    io = {}
    for case, make in (("a", case_a), ("b", case_b)):
        inp = make(cfg, g)
        check_margins(inp, cfg.radius)
        traj, logits = run(net, inp)
        for k, v in inp.items():
            io[f"{case}.{k}"] = v.to(torch.uint8) if v.dtype == torch.bool else v.float()
        io[f"{case}.traj"] = traj
        io[f"{case}.logits"] = logits
    save(io, os.path.join(out_dir, f"{name}_io.safetensors"), {"generator": "tools/nn/export_proposal_fixtures.py"})
    print(f"{name}: {sum(p.numel() for p in net.parameters())} parameters")


def export_transformer(out_dir: str) -> None:
    g = torch.Generator().manual_seed(77)
    out = {}
    for name, norm_first, act in (("post", False, "relu"), ("pre", True, "gelu")):
        layer = nn.TransformerEncoderLayer(12, 3, dim_feedforward=20, dropout=0.0, activation=act,
                                           batch_first=True, norm_first=norm_first).eval()
        with torch.no_grad():
            for pname, p in layer.named_parameters():
                noise = torch.randn(p.shape, generator=g)
                if pname.startswith("norm"):
                    p.copy_((1.0 if pname.endswith("weight") else 0.0) + 0.2 * noise)
                else:
                    p.copy_(noise / float(p.shape[-1] if p.dim() > 1 else p.shape[0]) ** 0.5)
        x = torch.randn(3, 5, 12, generator=g)
        pad = torch.zeros(3, 5, dtype=torch.bool)
        pad[1, 0] = pad[1, 3] = True
        pad[2, 4] = True
        y = layer(x, src_key_padding_mask=pad)          # autograd on: the reference (slow) path
        y_none = layer(x)
        for k, v in layer.state_dict().items():
            out[f"{name}.{k}"] = v.detach().float()
        out[f"{name}.x"] = x
        out[f"{name}.pad"] = pad.to(torch.uint8)
        out[f"{name}.y"] = y.detach()
        out[f"{name}.y_none"] = y_none.detach()
    save(out, os.path.join(out_dir, "transformer_layers.safetensors"), {"generator": "tools/nn/export_proposal_fixtures.py"})


def main(out_dir: str) -> None:
    torch.manual_seed(0)
    route = ProposalNetConfig(embed=16, heads=2, temporal_layers=2, global_layers=2, route_waypoints=8)
    noroute = ProposalNetConfig(embed=16, heads=4, temporal_layers=1, global_layers=1, route_waypoints=8,
                                route_embedding=False, ffn_multiplier=2)
    export_proposal(out_dir, "proposal_route", route, 2024)
    export_proposal(out_dir, "proposal_noroute", noroute, 2025)
    export_transformer(out_dir)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/nn")
