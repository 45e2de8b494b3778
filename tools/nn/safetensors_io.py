"""A minimal safetensors writer and reader (the format: an 8-byte little-endian header length, a JSON
header of name -> dtype, shape, data_offsets, then the raw little-endian tensor bytes). Needs only
PyTorch (Debian's python3-torch); no other package.
"""
import json
import struct

import torch

_DTYPES = {
    torch.float32: "F32",
    torch.float64: "F64",
    torch.float16: "F16",
    torch.bfloat16: "BF16",
    torch.int64: "I64",
    torch.int32: "I32",
    torch.int16: "I16",
    torch.int8: "I8",
    torch.uint8: "U8",
    torch.bool: "BOOL",
}


def _tensor_bytes(t: torch.Tensor) -> bytes:
    t = t.detach().contiguous().cpu()
    if t.dtype == torch.bfloat16:
        t = t.view(torch.int16)
    return t.numpy().tobytes()


def save(tensors: dict, path: str, metadata: dict | None = None) -> None:
    """Writes `tensors` (name -> torch.Tensor) to `path`, tensors in name order, no holes."""
    header = {}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        t = tensors[name]
        if t.dtype not in _DTYPES:
            raise ValueError(f"{name}: unsupported dtype {t.dtype}")
        b = _tensor_bytes(t)
        header[name] = {"dtype": _DTYPES[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)  # align the data to 8 bytes, as the reference writer does
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def save_module(module: torch.nn.Module, path: str, config: dict, **metadata: str) -> None:
    """Writes a module's state_dict() as float32 with its configuration (the strings hype reads back,
    e.g. EgoUNet.config() or ProposalNetConfig.metadata()) and any further `metadata` entries, in order."""
    save({k: v.detach().float() for k, v in module.state_dict().items()}, path, {**config, **metadata})


def load(path: str) -> dict:
    """Reads a file written by save() back into torch tensors (float and integer dtypes)."""
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    base = 8 + n
    rev = {v: k for k, v in _DTYPES.items()}
    out = {}
    for name, e in header.items():
        if name == "__metadata__":
            continue
        b, end = e["data_offsets"]
        dtype = rev[e["dtype"]]
        raw = bytearray(data[base + b : base + end])
        if dtype == torch.bfloat16:
            t = torch.frombuffer(raw, dtype=torch.int16).view(torch.bfloat16)
        else:
            t = torch.frombuffer(raw, dtype=dtype) if raw else torch.empty(0, dtype=dtype)
        out[name] = t.reshape(e["shape"]).clone()
    return out
