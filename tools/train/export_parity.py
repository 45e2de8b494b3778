"""Writes <models>/parity.safetensors: PyTorch's outputs of every network in a weight folder on two real
samples, for the C++ test that loads the shipped weights (tests/planner/learned_test.cpp).

    /usr/bin/python3 tools/train/export_parity.py --models models/ngsim-realtime --shards shards/val

Proposal networks (proposal-realtime*.safetensors): the first two samples of the shards, cut to the
agents and lanes the file was trained with ("max_agents", "max_lane_segments"): <stem>.pos, .heading,
.valid, .lanes, .route, .ego_step (inputs; every lane given is real; the ego's step read by a network
with the velocity prior only) and <stem>.traj, .logits (outputs).
U-Nets (unet-realtime*.safetensors): the central 32 x 32 cells of the same samples' pooled X and E
(the network at downsample 1, the function it computes on the pooled rasters): <stem>.x, .e and <stem>.y,
the probabilities (decode_coarse); a prior U-Net (metadata "prior") also <stem>.prior, its input P (the
shards' prior, or prior_plain for an unconditioned one; shards exported with --prior)."""
from __future__ import annotations

import argparse
import os
import sys

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "nn"))
sys.path.insert(0, HERE)
from hype_data import ShardDataset, read_safetensors  # noqa: E402
from proposal_net import ProposalNet, ProposalNetConfig  # noqa: E402
from unet import EgoUNet  # noqa: E402
import safetensors_io  # noqa: E402

CROP = 32
STEP_SECONDS = 0.1  # the velocity prior's step (train_proposal.py --step-seconds)


def proposal_config(meta: dict) -> ProposalNetConfig:
    c = ProposalNetConfig()
    for k, v in meta.items():
        if hasattr(c, k):
            cur = getattr(c, k)
            setattr(c, k, v == "true" if isinstance(cur, bool) else type(cur)(v))
    return c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", required=True)
    ap.add_argument("--shards", required=True)
    a = ap.parse_args()
    ds = ShardDataset(a.shards, priors="prior" in ShardDataset(a.shards).shards[0].arrays)
    items = [ds[0], ds[len(ds) // 2]]
    out = {}
    for f in sorted(os.listdir(a.models)):
        if not f.endswith(".safetensors") or f == "parity.safetensors":
            continue
        path, stem = os.path.join(a.models, f), f[: -len(".safetensors")]
        arrays, meta = read_safetensors(path)
        state = {k: torch.from_numpy(v.copy()) for k, v in arrays.items()}
        if f.startswith("proposal"):
            cfg = proposal_config(meta)
            net = ProposalNet(cfg)
            net.load_state_dict(state)
            net.eval()
            n, m = int(meta.get("max_agents", 50)), int(meta.get("max_lane_segments", 100))
            for i, it in enumerate(items):
                valid = it["agent_valid"][:n]
                keep = int(valid.any(dim=1).sum())
                lanes = it["lanes"][:m][it["lane_valid"][:m]]
                inp = {"pos": it["agent_positions"][:keep], "heading": it["agent_headings"][:keep], "valid": valid[:keep],
                       "lanes": lanes, "route": it["route"], "ego_step": (it["ego_speed"] * STEP_SECONDS).reshape(1)}
                with torch.no_grad():
                    traj, logits = net(inp["pos"][None], inp["heading"][None], inp["valid"][None], lanes[None],
                                       torch.ones(1, lanes.shape[0], dtype=torch.bool), inp["route"][None], inp["ego_step"])
                for k, v in inp.items():
                    out[f"{stem}.{i}.{k}"] = v.float() if v.dtype == torch.bool else v
                out[f"{stem}.{i}.traj"], out[f"{stem}.{i}.logits"] = traj[0], logits[0]
        elif f.startswith("unet"):
            widths = tuple(int(w) for w in meta["widths"].split(","))
            net = EgoUNet(in_channels=int(meta["in_channels"]), ego_channels=int(meta["ego_channels"]),
                          out_channels=int(meta["out_channels"]), widths=widths, conditioned=meta["conditioned"] == "1",
                          downsample=1, prior="prior" in meta, raise_only=meta.get("prior_correction") == "raise_only")
            if net.prior and "prior" not in items[0]:
                raise SystemExit(f"{f} is a prior U-Net: export the shards with hype_export --prior")
            net.load_state_dict(state)
            net.eval()
            for i, it in enumerate(items):
                h, w = it["x"].shape[1:]
                r0, c0 = (h - CROP) // 2, (w - CROP) // 2
                x = it["x"][:, r0 : r0 + CROP, c0 : c0 + CROP].contiguous()
                e = it["e"][:, r0 : r0 + CROP, c0 : c0 + CROP].contiguous()
                pr = None
                if net.prior:
                    pr = it["prior" if net.conditioned else "prior_plain"][:, r0 : r0 + CROP, c0 : c0 + CROP].contiguous()
                    out[f"{stem}.{i}.prior"] = pr
                with torch.no_grad():
                    y = net.decode_coarse(net.encode(x[None]), e[None] if net.conditioned else None,
                                          pr[None] if pr is not None else None)[0]
                out[f"{stem}.{i}.x"], out[f"{stem}.{i}.e"], out[f"{stem}.{i}.y"] = x, e.to(torch.uint8), y
    safetensors_io.save(out, os.path.join(a.models, "parity.safetensors"),
                        {"generator": "tools/train/export_parity.py", "torch": torch.__version__})
    print(f"wrote {os.path.join(a.models, 'parity.safetensors')}: {len(out)} tensors")
    return 0


if __name__ == "__main__":
    sys.exit(main())
