"""Times the ego-conditioned U-Net (tools/nn/unet.py) in PyTorch on the CPU, for comparison with hype's C++
inference (benchmarks/unet_bench.cpp, BM_OccupancyUNet/*): the same architectures, the occupancy stage of
one planning cycle = encode(X) once + decode(E) for each of K proposals (K = 1: a full forward; K = 3: the
paper's), output at the grid's resolution (30 x 400 x 400; nearest upsampling for downsampled networks),
batch of one, torch.inference_mode(), 1 and 2 threads (torch.set_num_threads), warm-up runs, then the
median of several timed runs. Random weights and inputs: the timing does not depend on the values.

    /usr/bin/python3 tools/nn/bench_unet_torch.py [--repeats 7] [--configs paper,realtime,half]
                                                  [--threads 1,2] [--export-dir DIR]

--export-dir writes each configuration's weights as DIR/unet_bench_<config>.safetensors; run the C++
benchmark with HYPE_UNET_BENCH_WEIGHTS=DIR to time exactly those weights there.
"""
import argparse
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from safetensors_io import save_module  # noqa: E402
from unet import EgoUNet  # noqa: E402

# The configurations of benchmarks/unet_bench.cpp: name -> (widths, downsample).
CONFIGS = {
    "paper": ((16, 32, 64, 128), 1),
    "realtime": ((16, 32, 64), 4),
    "half": ((8, 16, 32, 64), 2),
}


def cycle(net: EgoUNet, x: torch.Tensor, es: list) -> torch.Tensor:
    feats = net.encode(x)
    y = None
    for e in es:
        y = net.decode(feats, e)
    return y


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--ks", default="1,3")
    ap.add_argument("--export-dir", default=None)
    args = ap.parse_args()

    g = torch.Generator().manual_seed(3)
    x = (torch.rand(1, 26, 400, 400, generator=g) < 0.1).float()
    es = [(torch.rand(1, 30, 400, 400, generator=g) < 0.1).float() for _ in range(3)]
    print(f"torch {torch.__version__}, {torch.backends.cpu.get_cpu_capability() if hasattr(torch.backends, 'cpu') else ''}"
          f" mkldnn {torch.backends.mkldnn.is_available()}")
    print("| config | K | threads | median ms | min ms | runs |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in args.configs.split(","):
        widths, f = CONFIGS[name]
        torch.manual_seed(7)
        net = EgoUNet(26, 30, 30, widths, True, f).eval()
        if args.export_dir:
            os.makedirs(args.export_dir, exist_ok=True)
            save_module(net, os.path.join(args.export_dir, f"unet_bench_{name}.safetensors"), net.config(),
                        generator="tools/nn/bench_unet_torch.py")
        for threads in (int(t) for t in args.threads.split(",")):
            torch.set_num_threads(threads)
            for k in (int(v) for v in args.ks.split(",")):
                with torch.inference_mode():
                    for _ in range(args.warmup):
                        cycle(net, x, es[:k])
                    times = []
                    for _ in range(args.repeats):
                        t0 = time.perf_counter()
                        y = cycle(net, x, es[:k])
                        times.append(time.perf_counter() - t0)
                    assert y.shape == (1, 30, 400, 400)
                print(f"| {name} | {k} | {threads} | {statistics.median(times) * 1e3:.1f} | {min(times) * 1e3:.1f} "
                      f"| {len(times)} |", flush=True)


if __name__ == "__main__":
    main()
