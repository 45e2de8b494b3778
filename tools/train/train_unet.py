"""Trains the ego-conditioned occupancy U-Net (tools/nn/unet.py) on hype_export shards.

    /usr/bin/python3 tools/train/train_unet.py --train shards/train --val shards/val --out models/ngsim-realtime
    torchrun --standalone --nproc_per_node 2 --redirects 2 --tee 2 tools/train/train_unet.py ...
                                        (DistributedDataParallel: gloo on CPU, nccl with GPUs; the
                                        --redirects/--tee work around Debian 12's torchrun; docs/training.md)

The shards hold X, E and Y max-pooled by their `downsample` (4: 100 x 100 cells of 1 m); the network is
trained at that resolution with downsample 1 and saved with the shards' downsample, which is the same
function on the full-resolution rasters (the U-Net's first operation is that max pool). Loss: BCE with
logits on the coarse head (or the focal variant, alpha 0.25, gamma 2), AdamW, cosine schedule. Each epoch
the validation set is scored with tools/train/metrics.py (PR-AUC, soft-IoU, ECE, Brier at 1, 2, 3 s and
the mean over the steps); the best epoch by mean PR-AUC is written as <out>/<name>.safetensors (hype's
loader reads it), with <name>.ckpt (resume with --resume), <name>.history.jsonl and <name>.png.
"""
from __future__ import annotations

import argparse
import sys

import torch
import torch.nn.functional as F

from train_common import HERE, Dist, Run, git_commit, seed_everything

sys.path.insert(0, HERE)
from hype_data import ShardDataset  # noqa: E402
from metrics import OccupancyMetrics  # noqa: E402
from unet import EgoUNet  # noqa: E402
import safetensors_io  # noqa: E402


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", required=True, help="folder (or file) of training shards")
    ap.add_argument("--val", required=True, help="folder (or file) of validation shards")
    ap.add_argument("--out", required=True, help="folder for the weights, checkpoint, history and picture")
    ap.add_argument("--name", default=None, help="file name stem (default: unet-realtime[-unconditioned][-focal])")
    ap.add_argument("--widths", default="16,32,64")
    ap.add_argument("--unconditioned", action="store_true", help="the paper's M1 ablation: ignore E")
    ap.add_argument("--focal", action="store_true", help="focal loss (alpha 0.25, gamma 2) instead of BCE")
    ap.add_argument("--raise-only", action="store_true",
                    help="with --prior: the correction may only raise the prior (the head floored at 0), trained so")
    ap.add_argument("--prior", action="store_true",
                    help="correct the constant-velocity prior (shards exported with hype_export --prior; tools/nn/unet.py)")
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads per process")
    ap.add_argument("--max-steps", type=int, default=0, help="stop each epoch after this many steps (smoke tests)")
    ap.add_argument("--max-val", type=int, default=0, help="validate on at most this many samples (0: all)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    if a.raise_only and not a.prior:
        ap.error("--raise-only corrects a prior: it needs --prior")
    return a


def focal_loss(logits: torch.Tensor, y: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    p = torch.sigmoid(logits)
    ce = F.binary_cross_entropy_with_logits(logits, y, reduction="none")
    pt = p * y + (1 - p) * (1 - y)
    a = alpha * y + (1 - alpha) * (1 - y)
    return (a * (1 - pt) ** gamma * ce).mean()


def prior_key(net: EgoUNet) -> str:
    """The conditioned network corrects the ego-conditioned prior, the unconditioned one the plain prior."""
    return "prior" if net.conditioned else "prior_plain"


@torch.no_grad()
def validate(net: EgoUNet, val: ShardDataset, limit: int, batch: int) -> dict:
    net.eval()
    m = None
    n = len(val) if limit <= 0 else min(limit, len(val))
    for b0 in range(0, n, batch):
        items = [val[i] for i in range(b0, min(n, b0 + batch))]
        x = torch.stack([it["x"] for it in items])
        e = torch.stack([it["e"] for it in items])
        y = torch.stack([it["y"] for it in items])
        pr = torch.stack([it[prior_key(net)] for it in items]) if net.prior else None
        p = net.decode_coarse(net.encode(x), e if net.conditioned else None, pr)
        if m is None:
            m = OccupancyMetrics(p.shape[1])
        for t in range(p.shape[1]):
            m.add(t + 1, p[:, t].numpy(), y[:, t].numpy())
    net.train()
    out = {}
    for t in (10, 20, 30):
        if t <= m.steps:
            s = m.step(t)
            for k in ("pr_auc", "soft_iou", "ece", "brier"):
                out[f"{k}_{t // 10}s"] = s[k]
    for k, v in m.mean().items():
        if k in ("pr_auc", "soft_iou", "ece", "brier"):
            out[f"{k}_mean"] = v
    return out


class _Logits(torch.nn.Module):
    """EgoUNet's encode + decode_logits as one forward, so that DistributedDataParallel sees one call."""

    def __init__(self, net: EgoUNet):
        super().__init__()
        self.net = net

    def forward(self, x, e, prior=None):
        return self.net.decode_logits(self.net.encode(x), e, prior)


def main() -> int:
    a = parse()
    torch.set_num_threads(a.threads)
    d = Dist()
    g = seed_everything(a.seed)
    train, val = ShardDataset(a.train, priors=a.prior), ShardDataset(a.val, priors=a.prior)
    meta = train.shards[0].meta
    f = int(meta["downsample"])
    widths = tuple(int(w) for w in a.widths.split(","))
    name = a.name or ("unet-realtime" + ("-prior" if a.prior else "") + ("-raise" if a.raise_only else "") +
                      ("-unconditioned" if a.unconditioned else "") + ("-focal" if a.focal else ""))
    sample = train[0]
    net = EgoUNet(in_channels=sample["x"].shape[0], ego_channels=sample["e"].shape[0], out_channels=sample["y"].shape[0],
                  widths=widths, conditioned=not a.unconditioned, downsample=1, prior=a.prior,
                  raise_only=a.raise_only)
    with torch.no_grad():  # start from the base rate (about 2 % of the cells) rather than 0.5; with a prior, from it
        net.head.bias.fill_(0.0 if a.prior else -4.0)
    model = d.wrap(_Logits(net))  # encode + decode_logits in one forward, as DistributedDataParallel needs
    run = Run(a, d, model, net, name, -1.0, g, train)
    for epoch, steps in run.epochs():
        def loss_of(batch):
            x, e, y = batch["x"].to(d.device), batch["e"].to(d.device), batch["y"].to(d.device)
            pr = batch[prior_key(net)].to(d.device) if a.prior else None
            logits = model(x, e if not a.unconditioned else None, pr)
            return focal_loss(logits, y) if a.focal else F.binary_cross_entropy_with_logits(logits, y)

        train_loss = run.train_epoch(epoch, steps, loss_of)
        if d.main:
            metrics = validate(net, val, a.max_val, 2 * a.batch)
            print(f"epoch {epoch + 1}: loss {train_loss:.5f}, val PR-AUC {metrics['pr_auc_mean']:.4f} soft-IoU "
                  f"{metrics['soft_iou_mean']:.4f} ECE {metrics['ece_mean']:.4f} Brier {metrics['brier_mean']:.5f}", flush=True)
            if metrics["pr_auc_mean"] > run.best:
                run.best = metrics["pr_auc_mean"]
                cfg = net.config()
                cfg["downsample"] = str(f)  # the saved network pools the full-resolution rasters itself
                safetensors_io.save_module(net, run.weights, cfg, trained_on=a.train, epoch=str(epoch + 1),
                                           seed=str(a.seed), loss="focal" if a.focal else "bce", commit=git_commit(),
                                           val_pr_auc_mean=f"{run.best:.6f}")
            run.end_epoch(epoch, train_loss, metrics, ["pr_auc_mean", "soft_iou_mean", "brier_mean"])
        d.barrier()
    run.finish("best_val_pr_auc_mean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
