"""Reading hype_export's training shards (the format: include/hype/data/training_sample.hpp and
docs/training.md) as a PyTorch Dataset. Needs numpy and torch only (Debian's python3-numpy and
python3-torch on /usr/bin/python3).

    from hype_data import ShardDataset
    ds = ShardDataset("shards/train")          # a folder of *.safetensors, or a list of files
    s = ds[0]                                  # a dict of tensors, see ShardDataset.__getitem__
    loader = torch.utils.data.DataLoader(ds, batch_size=8, shuffle=True)
"""
from __future__ import annotations

import json
import os
import struct

import numpy as np
import torch

FORMAT = "hype-training-1"

_NP = {"F32": np.float32, "F64": np.float64, "F16": np.float16, "I64": np.int64, "I32": np.int32, "I16": np.int16,
       "I8": np.int8, "U8": np.uint8, "BOOL": np.bool_}

_MAX_HEADER = 100 << 20  # bytes


def read_safetensors(path: str) -> tuple[dict, dict]:
    """The tensors of a safetensors file as numpy arrays (views of one read-only memory map), and its
    metadata. Raises ValueError naming the file for a malformed one."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) < 8:
            raise ValueError(f"{path}: truncated (no header length)")
        (n,) = struct.unpack("<Q", head)
        if n > min(size - 8, _MAX_HEADER):
            raise ValueError(f"{path}: header length {n} does not fit the file ({size} bytes)")
        try:
            header = json.loads(f.read(n))
        except ValueError as e:
            raise ValueError(f"{path}: the header is not JSON: {e}") from None
    if not isinstance(header, dict):
        raise ValueError(f"{path}: the header is not a JSON object")
    meta = header.pop("__metadata__", {}) or {}
    data = np.memmap(path, dtype=np.uint8, mode="r", offset=8 + n) if size > 8 + n else np.zeros(0, np.uint8)
    out = {}
    for name, e in header.items():
        try:
            dtype = np.dtype(_NP[e["dtype"]]).newbyteorder("<")
            shape = tuple(int(d) for d in e["shape"])
            b, end = (int(v) for v in e["data_offsets"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{path}: tensor '{name}' has a bad dtype, shape or offsets") from None
        count = int(np.prod(shape)) if shape else 1
        if not 0 <= b <= end <= len(data) or end - b != count * dtype.itemsize:
            raise ValueError(f"{path}: tensor '{name}' has offsets [{b}, {end}] that do not match shape {shape} of {e['dtype']}")
        out[name] = data[b:end].view(dtype).reshape(shape)
    return out, meta


def unpack_bits(bits: np.ndarray, h: int, w: int) -> np.ndarray:
    """[..., B] packed bytes (the first cell in the most significant bit) -> [..., h, w] float32 of 0 and 1."""
    cells = np.unpackbits(np.asarray(bits), axis=-1, count=h * w)
    return cells.reshape(*bits.shape[:-1], h, w).astype(np.float32)


class Shard:
    """One shard file: its arrays (memory-mapped), metadata and geometry."""

    RASTER_KEYS = ("x_bits", "x_direction", "e_bits", "y_bits")
    DENSE_KEYS = ("x", "e", "y")

    def __init__(self, path: str):
        self.path = path
        self.arrays, self.meta = read_safetensors(path)
        m = self.meta
        if m.get("format") != FORMAT:
            raise ValueError(f"{path}: format '{m.get('format')}', expected '{FORMAT}' (a hype_export shard)")
        try:
            self.rows = int(m["layout_rows"]) // int(m["downsample"])
            self.cols = int(m["layout_cols"]) // int(m["downsample"])
            self.samples = int(m["samples"])
            self.bit_channels = [int(c) for c in m["x_bit_channels"].split(",")]
            self.direction_channels = [int(c) for c in m["x_direction_channels"].split(",")]
        except (KeyError, ValueError):
            raise ValueError(f"{path}: incomplete metadata") from None
        self.channels = len(self.bit_channels) + len(self.direction_channels)
        self.files = m.get("files", "").split("\n")
        self.sites = m.get("sites", "").split("\n")
        self.dense = m.get("rasters") == "dense"
        need = self.DENSE_KEYS if self.dense else self.RASTER_KEYS
        for k in need + ("agent_positions", "agent_headings", "agent_valid", "lanes", "lane_valid", "route", "ego_future",
                         "ego_speed", "ego_size", "ego_id", "step", "file_index"):
            if k not in self.arrays:
                raise ValueError(f"{path}: no tensor '{k}'")
            if self.arrays[k].shape[0] != self.samples:
                raise ValueError(f"{path}: tensor '{k}' holds {self.arrays[k].shape[0]} samples, the metadata says {self.samples}")
        fi = self.arrays["file_index"]
        if len(fi) and (fi.min() < 0 or fi.max() >= len(self.files)):
            raise ValueError(f"{path}: a file index outside the file list")

    def rasters(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X [C, h, w], E [F, h, w], Y [F, h, w] of sample i, float32."""
        a = self.arrays
        if self.dense:
            return (np.array(a["x"][i], dtype=np.float32), np.array(a["e"][i], dtype=np.float32),
                    np.array(a["y"][i], dtype=np.float32))
        x = np.empty((self.channels, self.rows, self.cols), np.float32)
        x[self.bit_channels] = unpack_bits(a["x_bits"][i], self.rows, self.cols)
        x[self.direction_channels] = a["x_direction"][i]
        return x, unpack_bits(a["e_bits"][i], self.rows, self.cols), unpack_bits(a["y_bits"][i], self.rows, self.cols)

    def priors(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The constant-velocity priors of sample i (hype_export --prior): conditioned and plain, [F, h, w]
        float32 in [0, 1] (the stored bytes / 255)."""
        a = self.arrays
        if "prior" not in a or "prior_plain" not in a:
            raise ValueError(f"{self.path}: no prior tensors (export with hype_export --prior)")
        return (a["prior"][i].astype(np.float32) / np.float32(255.0), a["prior_plain"][i].astype(np.float32) / np.float32(255.0))


class ShardDataset(torch.utils.data.Dataset):
    """The samples of hype_export shards, in file order then sample order.

    Each item is a dict of tensors (no batch axis):
      x [C, h, w], e [F, h, w], y [F, h, w]            float32, the U-Net's input, conditioning and target
      agent_positions [N, T+1, 2], agent_headings [N, T+1] float32; agent_valid [N, T+1] bool
      lanes [M, 4] float32, lane_valid [M] bool, route [L, 3] float32   (the proposal network's input)
      ego_future [F, 3] float32                          the regression target (x, y, heading), ego frame
      ego_speed [], ego_size [2] float32; ego_id, step, file_index [] int64
    and the strings file and site (collated to lists by the default DataLoader).
    `rasters=False` leaves x, e and y out (for the proposal network alone: much faster); with shards
    exported with --prior, `priors=True` adds prior and prior_plain [F, h, w] float32 in [0, 1]."""

    def __init__(self, source, rasters: bool = True, priors: bool = False):
        if isinstance(source, (str, os.PathLike)) and not os.path.exists(source):
            raise ValueError(f"{os.fspath(source)}: no such file or folder")
        if isinstance(source, (str, os.PathLike)) and os.path.isdir(source):
            paths = sorted(os.path.join(source, f) for f in os.listdir(source) if f.endswith(".safetensors"))
        elif isinstance(source, (str, os.PathLike)):
            paths = [os.fspath(source)]
        else:
            paths = [os.fspath(p) for p in source]
        if not paths:
            raise ValueError(f"no shard in {source}")
        self.shards = [Shard(p) for p in paths]
        self.rasters = rasters
        self.priors = priors
        for sh in self.shards if priors else []:
            for k in ("prior", "prior_plain"):
                if k not in sh.arrays:
                    raise ValueError(f"{sh.path}: no tensor '{k}' (export with hype_export --prior)")
                if sh.arrays[k].shape != (sh.samples, int(sh.meta["layout_future_steps"]), sh.rows, sh.cols):
                    raise ValueError(f"{sh.path}: tensor '{k}' has shape {list(sh.arrays[k].shape)}")
        self.index = [(s, i) for s in range(len(self.shards)) for i in range(self.shards[s].samples)]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, k: int) -> dict:
        s, i = self.index[k]
        sh = self.shards[s]
        a = sh.arrays
        item = {
            "agent_positions": torch.from_numpy(np.array(a["agent_positions"][i])),
            "agent_headings": torch.from_numpy(np.array(a["agent_headings"][i])),
            "agent_valid": torch.from_numpy(np.array(a["agent_valid"][i]) != 0),
            "lanes": torch.from_numpy(np.array(a["lanes"][i])),
            "lane_valid": torch.from_numpy(np.array(a["lane_valid"][i]) != 0),
            "route": torch.from_numpy(np.array(a["route"][i])),
            "ego_future": torch.from_numpy(np.array(a["ego_future"][i])),
            "ego_speed": torch.tensor(float(a["ego_speed"][i])),
            "ego_size": torch.from_numpy(np.array(a["ego_size"][i])),
            "ego_id": torch.tensor(int(a["ego_id"][i])),
            "step": torch.tensor(int(a["step"][i])),
            "file_index": torch.tensor(int(a["file_index"][i])),
            "file": sh.files[int(a["file_index"][i])],
            "site": sh.sites[int(a["file_index"][i])] if int(a["file_index"][i]) < len(sh.sites) else "",
        }
        if self.rasters:
            x, e, y = sh.rasters(i)
            item["x"], item["e"], item["y"] = torch.from_numpy(x), torch.from_numpy(e), torch.from_numpy(y)
        if self.priors:
            p, q = sh.priors(i)
            item["prior"], item["prior_plain"] = torch.from_numpy(p), torch.from_numpy(q)
        return item
