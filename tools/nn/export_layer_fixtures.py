"""Exports golden fixtures for hype's nn layers (tests/data/nn/layers.safetensors): for each layer, random
weights in PyTorch's own parameter layout, an input, and PyTorch's output. Run with Debian's interpreter:

    /usr/bin/python3 tools/nn/export_layer_fixtures.py tests/data/nn/layers.safetensors
"""
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F

from safetensors_io import save


def main(path: str) -> None:
    torch.manual_seed(1234)
    out = {}

    def put(prefix, module=None, **tensors):
        if module is not None:
            for k, v in module.state_dict().items():
                out[f"{prefix}.{k}"] = v.float()
        for k, v in tensors.items():
            out[f"{prefix}.{k}"] = v.detach().float() if v.dtype.is_floating_point else v.detach()

    with torch.no_grad():
        lin = nn.Linear(7, 5)
        x = torch.randn(4, 7)
        put("linear", lin, x=x, y=lin(x))

        ln = nn.LayerNorm(6)
        ln.weight.normal_()
        ln.bias.normal_()
        x = torch.randn(3, 6) * 3 + 1
        put("layer_norm", ln, x=x, y=ln(x))

        mlp = nn.Sequential(nn.Linear(5, 8), nn.LayerNorm(8), nn.ReLU(), nn.Linear(8, 6), nn.LayerNorm(6), nn.ReLU(),
                            nn.Linear(6, 3))
        x = torch.randn(4, 5)
        put("mlp", mlp, x=x, y=mlp(x))

        mha = nn.MultiheadAttention(8, 2)
        q, k, v = torch.randn(3, 1, 8), torch.randn(5, 1, 8), torch.randn(5, 1, 8)
        pad = torch.tensor([[False, True, False, False, True]])
        y_pad, _ = mha(q, k, v, key_padding_mask=pad, need_weights=False)
        full = torch.rand(3, 5) < 0.4
        full[:, 0] = False  # every query keeps at least one key
        y_full, _ = mha(q, k, v, attn_mask=full, need_weights=False)
        y_none, _ = mha(q, k, v, need_weights=False)
        put("mha", mha, q=q[:, 0], k=k[:, 0], v=v[:, 0], pad=pad[0].to(torch.uint8), full=full.to(torch.uint8),
            y_pad=y_pad[:, 0], y_full=y_full[:, 0], y_none=y_none[:, 0])

        for name, (cin, cout, ksz, stride, padding, h, w) in {
            "conv_a": (3, 4, 3, 1, 1, 9, 11),
            "conv_b": (2, 5, 3, 2, 1, 10, 7),
            "conv_c": (4, 3, 1, 1, 0, 6, 5),
            "conv_d": (3, 2, 5, 2, 2, 13, 12),
        }.items():
            conv = nn.Conv2d(cin, cout, ksz, stride=stride, padding=padding)
            x = torch.randn(1, cin, h, w)
            put(name, conv, x=x[0], y=conv(x)[0])

        up = nn.ConvTranspose2d(4, 3, 2, stride=2)
        x = torch.randn(1, 4, 5, 6)
        put("up", up, x=x[0], y=up(x)[0])

        x = torch.randn(1, 3, 9, 8)
        put("pool", None, x=x[0], y2=F.max_pool2d(x, 2)[0], y4=F.max_pool2d(x, 4)[0])

        x = torch.randn(50) * 3
        put("act", None, x=x, gelu=F.gelu(x), sigmoid=torch.sigmoid(x), relu=F.relu(x))

    save(out, path, {"generator": "tools/nn/export_layer_fixtures.py", "torch": torch.__version__})
    print(f"wrote {len(out)} tensors to {path}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/nn/layers.safetensors")
