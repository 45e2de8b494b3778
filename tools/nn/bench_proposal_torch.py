"""Times the reference proposal network (tools/nn/proposal_net.py) in PyTorch on the synthetic scene of
benchmarks/proposal_net_bench.cpp, for comparison with BM_ProposalNet (the same configurations, the same
input values):

    paper     E = 128, 8 heads, 4 temporal + 3 global layers, K = 3, 50 agents, 100 lane segments, L = 20
    realtime  E = 64, 4 heads, 2 temporal + 1 global layers, K = 3, 32 agents, 60 lane segments, L = 20

Each (configuration, thread count) runs in inference mode after warm-up; the script prints the median and
the minimum over --repeats forward passes, per round, and the median over the rounds. It also times one
plain matrix product (torch.mm, [16384, 128] x [128, 256]) to show what this PyTorch build's BLAS delivers.

    /usr/bin/python3 tools/nn/bench_proposal_torch.py [--threads 1 2] [--rounds 3] [--repeats 7]
                                                     [--configs paper realtime] [--export DIR]

--export DIR writes the weights it times (proposal_bench_<config>.safetensors, the configuration in the
metadata) and PyTorch's output on the scene (proposal_bench_<config>_out.safetensors: traj, logits);
HYPE_PROPOSAL_BENCH_DIR=DIR makes BM_ProposalNet time those weights and report its difference from them.
"""
import argparse
import math
import os
import statistics
import time

import torch

from proposal_net import ProposalNet, ProposalNetConfig
from safetensors_io import save, save_module

CONFIGS = {
    "paper": (ProposalNetConfig(), 50, 100),
    "realtime": (ProposalNetConfig(embed=64, heads=4, temporal_layers=2, global_layers=1), 32, 60),
}


def synthetic_scene(cfg: ProposalNetConfig, N: int, M: int):
    """The scene of benchmarks/proposal_net_bench.cpp (computed in double, stored as float32)."""
    T = cfg.history_steps
    per_lane = M // 5
    pos = torch.zeros(1, N, T + 1, 2)
    heading = torch.zeros(1, N, T + 1)
    valid = torch.ones(1, N, T + 1, dtype=torch.bool)
    for i in range(N):
        lane = (i + 2) % 5
        d = 1.0 if lane >= 2 else -1.0
        y = (lane - 2.0) * 3.5
        x_now = 0.0 if i == 0 else float((i * 37) % 101) - 50.0
        v = 4.0 + 1.5 * (i % 7)
        for t in range(T + 1):
            back = (T - t) * 0.1
            pos[0, i, t, 0] = x_now - d * v * back
            pos[0, i, t, 1] = y
            heading[0, i, t] = 0.0 if d > 0 else math.pi
            valid[0, i, t] = not (i % 9 == 8 and t + 5 < T + 1)
    lanes = torch.zeros(1, per_lane * 5, 4)
    length = 100.0 / per_lane
    for k in range(5):
        d, y = (1.0 if k >= 2 else -1.0), (k - 2.0) * 3.5
        for q in range(per_lane):
            a = -50.0 + length * q
            b = a + length
            lanes[0, k * per_lane + q] = torch.tensor([a if d > 0 else b, y, b if d > 0 else a, y], dtype=torch.float64).float()
    lane_valid = torch.ones(1, per_lane * 5, dtype=torch.bool)
    route = torch.zeros(1, cfg.route_waypoints, 3)
    route[0, :, 0] = torch.arange(cfg.route_waypoints, dtype=torch.float64).mul(2.5).float()
    return pos, heading, valid, lanes, lane_valid, route


def time_forward(net, args, repeats: int) -> list:
    with torch.inference_mode():
        for _ in range(2):
            net(*args)
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            net(*args)
            out.append(time.perf_counter() - t0)
    return out


def gemm_gflops(repeats: int = 5) -> float:
    a, b = torch.randn(16384, 128), torch.randn(128, 256)
    torch.mm(a, b)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        torch.mm(a, b)
        ts.append(time.perf_counter() - t0)
    return 2.0 * 16384 * 128 * 256 / statistics.median(ts) / 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--export", default="")
    a = ap.parse_args()
    print(f"torch {torch.__version__}, {torch.backends.cpu.get_cpu_capability() if hasattr(torch.backends, 'cpu') else 'cpu'}")
    for name in a.configs:
        cfg, N, M = CONFIGS[name]
        torch.manual_seed(42)
        net = ProposalNet(cfg).eval()
        args = synthetic_scene(cfg, N, M)
        if a.export:
            os.makedirs(a.export, exist_ok=True)
            save_module(net, os.path.join(a.export, f"proposal_bench_{name}.safetensors"), cfg.metadata(),
                        generator="tools/nn/bench_proposal_torch.py")
            with torch.no_grad():
                traj, logits = net(*args)
            save({"traj": traj[0], "logits": logits[0]}, os.path.join(a.export, f"proposal_bench_{name}_out.safetensors"))
        for threads in a.threads:
            torch.set_num_threads(threads)
            medians = []
            for r in range(a.rounds):
                ts = time_forward(net, args, a.repeats)
                medians.append(statistics.median(ts))
                print(f"  {name} threads={threads} round {r}: median {1e3 * medians[-1]:.2f} ms, min {1e3 * min(ts):.2f} ms")
            print(f"PyTorch/{name}/threads:{threads}  median {1e3 * statistics.median(medians):.2f} ms "
                  f"(rounds {', '.join(f'{1e3 * m:.2f}' for m in medians)}); torch.mm {gemm_gflops():.1f} GFLOP/s")


if __name__ == "__main__":
    main()
