"""Exports the parity fixtures of hype's ego-conditioned U-Net (tests/nn/unet_test.cpp): for each small
configuration, two files in tests/data/nn/:

    unet_<name>.safetensors     the state_dict() of tools/nn/unet.py's EgoUNet with random weights, and
                                its configuration as metadata (what a trained network's export looks like)
    unet_<name>_io.safetensors  x [in, H, W] (F16: the values are rounded to half precision before
                                PyTorch runs, so they are exact), e0 and e1 [ego, H, W] (U8, binary), and
                                PyTorch's outputs y0 = net(x, e0) and y1 = net(x, e1) [out, H, W] (F32)

Run with Debian's interpreter (PyTorch 1.13, no other package):

    /usr/bin/python3 tools/nn/export_unet_fixtures.py tests/data/nn
"""
import os
import sys

import torch

from safetensors_io import save, save_module
from unet import EgoUNet

# name: (in, ego, out, widths, conditioned, downsample, H, W)
CONFIGS = {
    "paper_channels": (26, 30, 30, (4, 8, 16), True, 1, 16, 16),
    "depth4": (5, 3, 4, (4, 8, 16, 32), True, 1, 48, 40),
    "unconditioned_f2": (5, 3, 4, (4, 8, 16), False, 2, 32, 32),
    "f4": (5, 3, 4, (4, 8, 16), True, 4, 32, 48),
}


def main(folder: str) -> None:
    total = 0
    for i, (name, (cin, ego, out, widths, cond, f, h, w)) in enumerate(CONFIGS.items()):
        torch.manual_seed(100 + i)
        net = EgoUNet(cin, ego, out, widths, cond, f).eval()
        with torch.no_grad():
            # Variance-preserving weights (He) and spread biases, so that the activations neither vanish
            # nor explode through the levels and every ReLU sees both signs.
            for p in net.parameters():
                if p.dim() == 1:
                    p.uniform_(-0.2, 0.2)
                else:
                    torch.nn.init.kaiming_normal_(p, nonlinearity="relu")
            x = (torch.rand(1, cin, h, w) * 2.0 - 0.5).half().float()
            e0 = (torch.rand(1, ego, h, w) < 0.25).float()
            e1 = (torch.rand(1, ego, h, w) < 0.25).float()
            feats = net.encode(x)
            y0 = net.decode(feats, e0)
            y1 = net.decode(feats, e1)
            # The fixtures are only worth something if the output is not saturated and E matters.
            assert 0.05 < y0.std().item(), f"{name}: output too flat"
            if cond:
                assert (y0 - y1).abs().max().item() > 1e-3, f"{name}: E has no effect"
            assert torch.allclose(net(x, e0), y0)
        wpath = os.path.join(folder, f"unet_{name}.safetensors")
        save_module(net, wpath, net.config(), generator="tools/nn/export_unet_fixtures.py", torch=torch.__version__)
        io = {"x": x[0].half(), "e0": e0[0].to(torch.uint8), "e1": e1[0].to(torch.uint8), "y0": y0[0], "y1": y1[0]}
        iopath = os.path.join(folder, f"unet_{name}_io.safetensors")
        save(io, iopath, {"generator": "tools/nn/export_unet_fixtures.py", "config": name})
        size = os.path.getsize(wpath) + os.path.getsize(iopath)
        total += size
        print(f"{name}: {sum(v.numel() for v in net.state_dict().values())} parameters, y0 mean {y0.mean():.3f} std "
              f"{y0.std():.3f}, {size} bytes")
    print(f"total {total} bytes")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/nn")
