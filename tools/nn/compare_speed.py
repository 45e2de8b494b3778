"""Times hype's two reference networks against PyTorch in one run, on the same machine, with the same
architectures and the same weights, and prints the Eigen / PyTorch ratios as a markdown table:

  1. tools/nn/bench_unet_torch.py and tools/nn/bench_proposal_torch.py time the PyTorch definitions
     (tools/nn/unet.py, tools/nn/proposal_net.py) and export the weights they timed;
  2. hype_bench times BM_OccupancyUNet/* and BM_ProposalNet/* on those weights
     (HYPE_UNET_BENCH_WEIGHTS, HYPE_PROPOSAL_BENCH_DIR), reporting median real time over repetitions;
  3. the table: configuration, threads, PyTorch's median and best run, hype's median, and the ratios
     hype / PyTorch against both (<= 1: hype faster; the best run is the comparison kindest to PyTorch).

    /usr/bin/python3 tools/nn/compare_speed.py --bench build/benchmarks/hype_bench [--repetitions 5]
                                               [--threads 1,2] [--workdir /tmp/hype_nn_speed]

Only Debian's python3-torch is needed (the interpreter /usr/bin/python3). The PyTorch runs and the C++
runs take turns rather than overlapping, so each has the machine to itself.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def run(cmd, env=None) -> str:
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    sys.stderr.write(out.stdout)
    return out.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", required=True, help="path of hype_bench")
    ap.add_argument("--repetitions", type=int, default=5)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--workdir", default="/tmp/hype_nn_speed")
    ap.add_argument("--unet-configs", default="paper,realtime,half")
    ap.add_argument("--proposal-configs", default="paper,realtime")
    a = ap.parse_args()
    threads = [int(t) for t in a.threads.split(",")]
    os.makedirs(a.workdir, exist_ok=True)

    torch_ms, torch_min = {}, {}  # (network, config, k, threads) -> median ms, best ms
    if a.unet_configs:
        out = run([sys.executable, os.path.join(HERE, "bench_unet_torch.py"), "--configs", a.unet_configs,
                   "--threads", a.threads, "--export-dir", a.workdir])
        for m in re.finditer(r"^\| (\w+) \| (\d+) \| (\d+) \| ([\d.]+) \| ([\d.]+) \|", out, re.M):
            torch_ms[("unet", m[1], int(m[2]), int(m[3]))] = float(m[4])
            torch_min[("unet", m[1], int(m[2]), int(m[3]))] = float(m[5])
    if a.proposal_configs:
        out = run([sys.executable, os.path.join(HERE, "bench_proposal_torch.py"), "--configs", *a.proposal_configs.split(","),
                   "--threads", *map(str, threads), "--export", a.workdir])
        for m in re.finditer(r"^PyTorch/(\w+)/threads:(\d+)\s+median ([\d.]+) ms", out, re.M):
            torch_ms[("proposal", m[1], 1, int(m[2]))] = float(m[3])
        for m in re.finditer(r"^\s+(\w+) threads=(\d+) round \d+: median [\d.]+ ms, min ([\d.]+) ms", out, re.M):
            key = ("proposal", m[1], 1, int(m[2]))
            torch_min[key] = min(torch_min.get(key, float("inf")), float(m[3]))

    filters = []
    if a.unet_configs:
        filters.append("BM_OccupancyUNet/(" + "|".join(a.unet_configs.split(",")) + ")/")
    if a.proposal_configs:
        filters.append("BM_ProposalNet/(" + "|".join(a.proposal_configs.split(",")) + ")/")
    env = dict(os.environ, HYPE_UNET_BENCH_WEIGHTS=a.workdir, HYPE_PROPOSAL_BENCH_DIR=a.workdir)
    json_path = os.path.join(a.workdir, "hype_bench.json")
    run([a.bench, "--benchmark_filter=" + "|".join(filters), f"--benchmark_repetitions={a.repetitions}",
         "--benchmark_report_aggregates_only=true", "--benchmark_out=" + json_path, "--benchmark_out_format=json"], env)
    with open(json_path) as f:
        report = json.load(f)
    hype_ms, diff = {}, {}
    for b in report["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        name = b["run_name"]
        scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b["time_unit"]]
        m = re.match(r"BM_OccupancyUNet/(\w+)/k(\d+)/threads:(\d+)", name)
        if m:
            hype_ms[("unet", m[1], int(m[2]), int(m[3]))] = b["real_time"] * scale
            continue
        m = re.match(r"BM_ProposalNet/(\w+)/threads:(\d+)", name)
        if m:
            key = ("proposal", m[1], 1, int(m[2]))
            hype_ms[key] = b["real_time"] * scale
            if "max_abs_diff_vs_torch" in b:
                diff[key] = b["max_abs_diff_vs_torch"]

    print("| network | configuration | K | threads | PyTorch ms (median / best) | hype ms (median) | hype / PyTorch median | hype / PyTorch best |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for key in sorted(torch_ms, key=lambda k: (k[0] != "unet", k[1], k[2], k[3])):
        if key not in hype_ms:
            continue
        net, cfg, k, t = key
        note = f" (outputs agree to {diff[key]:.1e})" if key in diff else ""
        best = torch_min.get(key, torch_ms[key])
        print(f"| {'U-Net' if net == 'unet' else 'proposal'} | {cfg} | {k if net == 'unet' else '-'} | {t} | "
              f"{torch_ms[key]:.1f} / {best:.1f} | {hype_ms[key]:.1f} | {hype_ms[key] / torch_ms[key]:.2f} | "
              f"{hype_ms[key] / best:.2f}{note} |")
    ratios = [hype_ms[k] / torch_min.get(k, torch_ms[k]) for k in torch_ms if k in hype_ms]
    if ratios:
        print(f"\nhype / PyTorch's best run: median {statistics.median(ratios):.2f}, worst {max(ratios):.2f} over {len(ratios)} rows")


if __name__ == "__main__":
    main()
