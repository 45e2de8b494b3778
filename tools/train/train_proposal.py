"""Trains the ego proposal network (tools/nn/proposal_net.py) on hype_export shards, with HiVT's recipe.

    LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/openblas-pthread \\
    /usr/bin/python3 tools/train/train_proposal.py --train shards/train --val shards/val --out models/ngsim-realtime
    torchrun --standalone --nproc_per_node 2 --redirects 2 --tee 2 tools/train/train_proposal.py ...
                                        (DistributedDataParallel: gloo on CPU, nccl with GPUs; docs/training.md)

Configuration `realtime` (E = 64, 4 heads, 2 temporal and 1 global layer, K = 3; --no-route: the paper's
M0 ablation). Each sample keeps its --agents nearest agents (the ego first) and --lanes nearest lane
segments, the order hype_export (hype::proposal_net_input_builder) wrote them in, and each batch is cut to
its largest agent count. Loss (HiVT): winner-take-all regression, L1 (a Laplace NLL of fixed scale) on the
mode with the smallest summed L2 error, plus the cross-entropy of the logits against the detached soft
target softmax(-ADE_k); AdamW 5e-4 with weight decay 1e-4 on the Linear and attention weights only; cosine
schedule. Validation each epoch (tools/train/metrics.py): minADE / minFDE / MR at K = 1 and 3, top-1 ADE /
FDE; the best epoch (--select: by default the smallest minFDE_3, the shipped networks' rule;
`min_fde+top1`: the smallest minFDE_3 + top-1 FDE, for a user who takes the best-scored mode alone; on
NGSIM it met the top-1 target and planned worse, see the model card) is written as <out>/<name>.safetensors (hype's loader reads it) with
<name>.ckpt (resume with --resume), <name>.history.jsonl and <name>.png. Plan with the same --agents and
--lanes (hype::proposal_net_model_config::max_agents, max_lane_segments): the weights' metadata holds them.

Note: Debian's reference BLAS is about 4 times slower than OpenBLAS for this network; install
libopenblas0-pthread and point LD_LIBRARY_PATH at it as above (the system alternative stays unchanged).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import torch
import torch.nn.functional as F

from train_common import HERE, Dist, Run, git_commit, seed_everything

sys.path.insert(0, HERE)
from hype_data import ShardDataset  # noqa: E402
from metrics import score_proposals  # noqa: E402
from proposal_net import ProposalNet, ProposalNetConfig  # noqa: E402
import safetensors_io  # noqa: E402


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", required=True)
    ap.add_argument("--val", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--name", default=None, help="file name stem (default: proposal-realtime[-noroute])")
    ap.add_argument("--no-route", action="store_true", help="the paper's M0 ablation: no route embedding")
    ap.add_argument("--embed", type=int, default=64)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--temporal-layers", type=int, default=2)
    ap.add_argument("--global-layers", type=int, default=1)
    ap.add_argument("--modes", type=int, default=3)
    ap.add_argument("--velocity-prior", action="store_true",
                    help="predict residuals on the ego's constant velocity (its logged speed; hype's extension)")
    ap.add_argument("--step-seconds", type=float, default=0.1, help="duration of one step (the velocity prior's)")
    ap.add_argument("--agents", type=int, default=24, help="nearest agents kept, the ego included")
    ap.add_argument("--lanes", type=int, default=60, help="nearest lane segments kept")
    ap.add_argument("--epochs", type=int, default=14)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=0, help="stop each epoch after this many steps (smoke tests)")
    ap.add_argument("--select", choices=("min_fde", "min_fde+top1"), default="min_fde",
                    help="which validation score picks the kept epoch (smallest wins): minFDE_K alone, or "
                         "minFDE_K + top-1 FDE (K = 3, or 1 with fewer modes)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    return ap.parse_args()


def selection_score(m: dict, kbest: int, select: str) -> float:
    """The validation score --select ranks epochs by (smaller is better)."""
    score = m[f"min_fde_{kbest}"]
    if select == "min_fde+top1":
        score += m["top1_fde"]
    return score


def collate(items: list[dict], agents: int, lanes: int, step_seconds: float = 0.1) -> dict:
    """Stacks samples, keeping the nearest `agents` and `lanes`, cut to the batch's largest counts."""
    valid = torch.stack([it["agent_valid"][:agents] for it in items])
    n = max(1, int(valid.any(dim=2).sum(dim=1).max()))
    lv = torch.stack([it["lane_valid"][:lanes] for it in items])
    m = max(1, int(lv.sum(dim=1).max()))
    return {
        "pos": torch.stack([it["agent_positions"][:n] for it in items]),
        "heading": torch.stack([it["agent_headings"][:n] for it in items]),
        "valid": valid[:, :n],
        "lanes": torch.stack([it["lanes"][:m] for it in items]),
        "lane_valid": lv[:, :m],
        "route": torch.stack([it["route"] for it in items]),
        "future": torch.stack([it["ego_future"][:, :2] for it in items]),
        "ego_step": torch.stack([it["ego_speed"] for it in items]) * step_seconds,
    }


def wta_loss(traj: torch.Tensor, logits: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """HiVT's loss: L1 on the best mode (smallest summed L2) plus soft-target cross-entropy."""
    l2 = torch.linalg.norm(traj - y[:, None], dim=-1)       # [B, K, F]
    best = l2.sum(-1).argmin(dim=1)                          # [B]
    b = torch.arange(traj.shape[0])
    reg = (traj[b, best] - y).abs().mean()
    target = F.softmax(-l2.mean(-1), dim=1).detach()         # softmax(-ADE_k)
    cls = -(target * F.log_softmax(logits, dim=1)).sum(1).mean()
    return reg + cls


@torch.no_grad()
def validate(net: ProposalNet, val: ShardDataset, agents: int, lanes: int, batch: int, step_seconds: float) -> dict:
    net.eval()
    props, scores, truth = [], [], []
    for b0 in range(0, len(val), batch):
        bt = collate([val[i] for i in range(b0, min(len(val), b0 + batch))], agents, lanes, step_seconds)
        traj, logits = net(bt["pos"], bt["heading"], bt["valid"], bt["lanes"], bt["lane_valid"], bt["route"], bt["ego_step"])
        props.append(traj.numpy())
        scores.append(torch.softmax(logits, dim=1).numpy())
        truth.append(bt["future"].numpy())
    net.train()
    p, s, y = np.concatenate(props), np.concatenate(scores), np.concatenate(truth)
    out = {}
    for k in (1, 3, 6):
        if k <= p.shape[1]:
            r = score_proposals(p, s, y, k)
            out[f"min_ade_{k}"] = float(r["min_ade"].mean())
            out[f"min_fde_{k}"] = float(r["min_fde"].mean())
            out[f"miss_rate_{k}"] = float(r["miss"].mean())
            out["top1_ade"], out["top1_fde"] = float(r["top1_ade"].mean()), float(r["top1_fde"].mean())
    return out


def main() -> int:
    a = parse()
    torch.set_num_threads(a.threads)
    d = Dist()
    g = seed_everything(a.seed)
    train, val = ShardDataset(a.train, rasters=False), ShardDataset(a.val, rasters=False)
    meta = train.shards[0].meta
    cfg = ProposalNetConfig(embed=a.embed, heads=a.heads, temporal_layers=a.temporal_layers, global_layers=a.global_layers,
                            modes=a.modes, history_steps=int(meta["proposal_history_steps"]),
                            future_steps=int(meta["proposal_future_steps"]), radius=float(meta["proposal_radius"]),
                            route_waypoints=int(meta["proposal_route_waypoints"]), route_embedding=not a.no_route,
                            velocity_prior=a.velocity_prior)
    name = a.name or "proposal-realtime" + ("-noroute" if a.no_route else "")
    net = ProposalNet(cfg)
    model = d.wrap(net)
    run = Run(a, d, model, net, name, float("inf"), g, train, collate_fn=lambda items: collate(items, a.agents, a.lanes, a.step_seconds))
    kbest = 3 if a.modes >= 3 else 1
    for epoch, steps in run.epochs():
        def loss_of(bt):
            traj, logits = model(bt["pos"].to(d.device), bt["heading"].to(d.device), bt["valid"].to(d.device),
                                 bt["lanes"].to(d.device), bt["lane_valid"].to(d.device), bt["route"].to(d.device),
                                 bt["ego_step"].to(d.device))
            return wta_loss(traj, logits, bt["future"].to(d.device))

        train_loss = run.train_epoch(epoch, steps, loss_of)
        if d.main:
            m = validate(net, val, a.agents, a.lanes, 64, a.step_seconds)
            print(f"epoch {epoch + 1}: loss {train_loss:.4f}, val minADE_{kbest} {m[f'min_ade_{kbest}']:.3f} minFDE_{kbest} "
                  f"{m[f'min_fde_{kbest}']:.3f} MR {m[f'miss_rate_{kbest}']:.3f} top-1 FDE {m['top1_fde']:.3f}", flush=True)
            score = selection_score(m, kbest, a.select)
            if score < run.best:
                run.best = score
                safetensors_io.save_module(net, run.weights, cfg.metadata(), trained_on=a.train, epoch=str(epoch + 1),
                                           seed=str(a.seed), max_agents=str(a.agents), max_lane_segments=str(a.lanes),
                                           commit=git_commit(), val_min_fde=f"{m[f'min_fde_{kbest}']:.6f}",
                                           val_top1_fde=f"{m['top1_fde']:.6f}", selected_by=a.select)
            run.end_epoch(epoch, train_loss, m, [f"min_fde_{kbest}", "top1_fde"])
        d.barrier()
    run.finish("best_val_" + a.select.replace("+", "_plus_"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
