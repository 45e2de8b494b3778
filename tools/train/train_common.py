"""What the two training scripts share: seeding, torchrun / DistributedDataParallel setup, checkpoints
with resume, a progress bar with the running loss, AdamW parameter groups, the history file and the
training-curve picture."""
from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
import time

import numpy as np
import torch
import torch.distributed as dist

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "nn"))


def seed_everything(seed: int) -> torch.Generator:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    g = torch.Generator()
    g.manual_seed(seed)
    return g


class Dist:
    """torchrun's environment (WORLD_SIZE, RANK, LOCAL_RANK, MASTER_ADDR/PORT), or one process without it.
    Backend: nccl with CUDA, gloo on CPU."""

    def __init__(self):
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        self.local_rank = int(os.environ.get("LOCAL_RANK", "0"))
        self.cuda = torch.cuda.is_available()
        self.device = torch.device(f"cuda:{self.local_rank}" if self.cuda else "cpu")
        if self.world > 1:
            if self.cuda:
                torch.cuda.set_device(self.device)
            dist.init_process_group("nccl" if self.cuda else "gloo")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def wrap(self, model: torch.nn.Module) -> torch.nn.Module:
        model.to(self.device)
        if self.world == 1:
            return model
        return torch.nn.parallel.DistributedDataParallel(model, device_ids=[self.local_rank] if self.cuda else None)

    def mean(self, value: float) -> float:
        """The mean of a float over the processes."""
        if self.world == 1:
            return value
        t = torch.tensor([value], dtype=torch.float64)
        dist.all_reduce(t)
        return float(t) / self.world

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()

    def close(self) -> None:
        """Leaves the process group. With several processes this also ends the process (exit code 0):
        torch 1.13's DistributedDataParallel can deadlock in the interpreter's teardown (the Reducer's
        destructor joins a gloo worker thread that waits for the GIL), so every file must be written
        before this is called."""
        if self.world > 1:
            dist.barrier()
            dist.destroy_process_group()
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)


def adamw_groups(model: torch.nn.Module, weight_decay: float) -> list[dict]:
    """HiVT's groups: weight decay on the weights of Linear, Conv and MultiheadAttention layers only; none
    on biases, LayerNorm and embeddings/tokens."""
    decay, no_decay = set(), set()
    for mn, m in model.named_modules():
        for pn, p in m.named_parameters(recurse=False):
            full = f"{mn}.{pn}" if mn else pn
            if pn.endswith("weight") and isinstance(m, (torch.nn.Linear, torch.nn.Conv2d, torch.nn.ConvTranspose2d)):
                decay.add(full)
            elif pn == "in_proj_weight" and isinstance(m, torch.nn.MultiheadAttention):
                decay.add(full)
            else:
                no_decay.add(full)
    params = dict(model.named_parameters())
    no_decay = (no_decay | set(params)) - decay
    return [{"params": [params[n] for n in sorted(decay)], "weight_decay": weight_decay},
            {"params": [params[n] for n in sorted(no_decay)], "weight_decay": 0.0}]


def cosine(optimizer, epochs: int):
    return torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max(1, epochs), eta_min=0.0)


class Progress:
    """A one-line progress bar on stderr with the running (exponential) loss."""

    def __init__(self, total: int, what: str, enabled: bool):
        self.total, self.what, self.enabled = total, what, enabled
        self.loss = None
        self.t0 = time.time()

    def step(self, done: int, loss: float) -> None:
        self.loss = loss if self.loss is None else 0.9 * self.loss + 0.1 * loss
        if not self.enabled:
            return
        w = 30
        f = int(w * done / max(1, self.total))
        rate = done / max(1e-9, time.time() - self.t0)
        sys.stderr.write(f"\r{self.what} [{'#' * f}{' ' * (w - f)}] {done}/{self.total} loss {self.loss:.4f} "
                         f"{rate:.2f} it/s ")
        sys.stderr.flush()

    def end(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def save_checkpoint(path: str, model, optimizer, scheduler, epoch: int, best: float, history: list) -> None:
    m = model.module if hasattr(model, "module") else model
    tmp = path + ".tmp"
    torch.save({"model": m.state_dict(), "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
                "epoch": epoch, "best": best, "history": history, "torch_rng": torch.get_rng_state(),
                "numpy_rng": np.random.get_state(), "python_rng": random.getstate()}, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: str, model, optimizer, scheduler) -> tuple[int, float, list]:
    """Restores a checkpoint; returns (the next epoch, the best validation score, the history)."""
    c = torch.load(path, map_location="cpu")
    m = model.module if hasattr(model, "module") else model
    m.load_state_dict(c["model"])
    optimizer.load_state_dict(c["optimizer"])
    scheduler.load_state_dict(c["scheduler"])
    torch.set_rng_state(c["torch_rng"])
    np.random.set_state(c["numpy_rng"])
    random.setstate(c["python_rng"])
    return c["epoch"] + 1, c["best"], c["history"]


def write_history(path: str, history: list) -> None:
    with open(path, "w") as f:
        for h in history:
            f.write(json.dumps(h) + "\n")


def plot_curves(path: str, history: list, keys: list[str], title: str) -> bool:
    """Training loss and validation metrics per epoch as a PNG (python3-matplotlib); False without it."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    ep = [h["epoch"] + 1 for h in history]
    fig, axes = plt.subplots(1, 1 + len(keys), figsize=(4 * (1 + len(keys)), 3.2))
    axes[0].plot(ep, [h["train_loss"] for h in history], marker="o")
    axes[0].set_title("training loss")
    axes[0].set_xlabel("epoch")
    for ax, k in zip(axes[1:], keys):
        ax.plot(ep, [h[k] for h in history], marker="o")
        ax.set_title(f"validation {k}")
        ax.set_xlabel("epoch")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def finite(x: float) -> float:
    return x if math.isfinite(x) else float("nan")


def git_commit() -> str:
    """The checkout's short commit id, or "unknown"."""
    try:
        return subprocess.run(["git", "-C", HERE, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


class Run:
    """What both training scripts set up the same way: AdamW with HiVT's groups over `net`'s parameters,
    the cosine schedule, the output paths <out>/<name>.{ckpt,safetensors,history.jsonl,png}, resuming
    from the checkpoint (--resume), and the (distributed) loader over `train`."""

    def __init__(self, a, d: Dist, model, net, name: str, best: float, g: torch.Generator, train, collate_fn=None):
        self.a, self.d, self.model, self.name = a, d, model, name
        self.opt = torch.optim.AdamW(adamw_groups(net, a.weight_decay), lr=a.lr)
        self.sched = cosine(self.opt, a.epochs)
        os.makedirs(a.out, exist_ok=True)
        self.ckpt = os.path.join(a.out, name + ".ckpt")
        self.weights = os.path.join(a.out, name + ".safetensors")
        self.start, self.best, self.history = 0, best, []
        if a.resume and os.path.exists(self.ckpt):
            self.start, self.best, self.history = load_checkpoint(self.ckpt, model, self.opt, self.sched)
            if d.main:
                print(f"resumed from {self.ckpt} at epoch {self.start}")
        self.sampler = torch.utils.data.distributed.DistributedSampler(train, d.world, d.rank, shuffle=True, seed=a.seed) \
            if d.world > 1 else None
        self.loader = torch.utils.data.DataLoader(train, batch_size=a.batch, shuffle=self.sampler is None, sampler=self.sampler,
                                                  generator=g if self.sampler is None else None, drop_last=True,
                                                  num_workers=0, collate_fn=collate_fn)
        self.t0 = time.time()

    def epochs(self):
        """The epochs still to train, each with its number of steps (--max-steps caps them)."""
        for epoch in range(self.start, self.a.epochs):
            if self.sampler is not None:
                self.sampler.set_epoch(epoch)
            yield epoch, len(self.loader) if self.a.max_steps <= 0 else min(self.a.max_steps, len(self.loader))

    def train_epoch(self, epoch: int, steps: int, loss_of) -> float:
        """One epoch of `steps` optimizer steps on loss_of(batch); the mean loss over every process."""
        bar = Progress(steps, f"epoch {epoch + 1}/{self.a.epochs}", self.d.main and not self.a.quiet)
        total, count = 0.0, 0
        for i, batch in enumerate(self.loader):
            if i >= steps:
                break
            loss = loss_of(batch)
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            total += float(loss)
            count += 1
            bar.step(i + 1, total / count)
        bar.end()
        self.sched.step()
        return self.d.mean(total / max(1, count))

    def finish(self, what: str) -> None:
        """Rank 0 prints the result as JSON; every process leaves the process group."""
        if self.d.main:
            print(json.dumps({"weights": self.weights, what: self.best, "epochs": self.a.epochs,
                              "seconds": time.time() - self.t0}))
        self.d.close()

    def end_epoch(self, epoch: int, train_loss: float, metrics: dict, curve_keys: list[str]) -> None:
        """Rank 0: records the epoch, writes the checkpoint, the history and the picture."""
        self.history.append({"epoch": epoch, "train_loss": train_loss, "lr": self.opt.param_groups[0]["lr"],
                             "seconds": time.time() - self.t0, **metrics})
        save_checkpoint(self.ckpt, self.model, self.opt, self.sched, epoch, self.best, self.history)
        write_history(os.path.join(self.a.out, self.name + ".history.jsonl"), self.history)
        plot_curves(os.path.join(self.a.out, self.name + ".png"), self.history, curve_keys, self.name)
