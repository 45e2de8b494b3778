"""The Dataset over hype_export's shards: shapes and dtypes, the packed rasters against the C++ export's
own unpacking (--dense), batching, and a clear error for a bad file."""
import os
import subprocess

import numpy as np
import pytest
import torch

from hype_data import Shard, ShardDataset, read_safetensors


@pytest.fixture(scope="module")
def shards(hype_export, bundled_scenes, tmp_path_factory):
    out = tmp_path_factory.mktemp("shards")
    for name, extra in (("packed", []), ("dense", ["--dense"]), ("prior", ["--prior"])):
        subprocess.run([hype_export, bundled_scenes, "--out", str(out / name), "--stride", "20", "--max-cases", "9",
                        "--samples-per-file", "4", "--quiet", *extra], check=True, capture_output=True)
    return out


def test_shapes_dtypes_and_values(shards):
    ds = ShardDataset(str(shards / "packed"))
    assert len(ds) == 9 and len(ds.shards) == 3
    s = ds[0]
    assert s["x"].shape == (26, 100, 100) and s["x"].dtype == torch.float32
    assert s["e"].shape == (30, 100, 100) and s["y"].shape == (30, 100, 100)
    assert s["agent_positions"].shape == (50, 11, 2) and s["agent_headings"].shape == (50, 11)
    assert s["agent_valid"].dtype == torch.bool and s["agent_valid"].shape == (50, 11)
    assert s["lanes"].shape == (100, 4) and s["lane_valid"].dtype == torch.bool
    assert s["route"].shape == (20, 3) and s["ego_future"].shape == (30, 3)
    assert s["ego_id"].dtype == torch.int64 and s["file"].endswith(".xml") and s["site"].startswith("USA_")
    for i in range(len(ds)):
        s = ds[i]
        bits = torch.cat([s["x"][:23], s["x"][25:], s["e"], s["y"]])
        assert ((bits == 0) | (bits == 1)).all()
        assert s["x"][10].sum() > 0  # the ego's current box, at the grid's center
        assert s["x"][10, 48:52, 48:52].max() == 1
        assert s["e"][0].sum() > 0  # the logged ego future, first step
        assert s["agent_valid"][0, 10]  # the ego now, at the origin
        assert torch.allclose(s["agent_positions"][0, 10], torch.zeros(2), atol=1e-4)
        v = float(s["ego_speed"])
        assert torch.hypot(*s["ego_future"][0, :2]) <= v * 0.1 + 0.5  # the first future step is near
    assert any(ds[i]["y"].sum() > 0 for i in range(len(ds)))  # other agents' logged boxes


def test_packed_rasters_equal_the_cpp_unpacked_ones(shards):
    packed, dense = ShardDataset(str(shards / "packed")), ShardDataset(str(shards / "dense"))
    assert len(packed) == len(dense)
    for i in range(len(packed)):
        a, b = packed[i], dense[i]
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], torch.Tensor):
                assert torch.equal(a[k], b[k]), (i, k)
            else:
                assert a[k] == b[k]
    arrays, meta = read_safetensors(packed.shards[0].path)
    assert meta["format"] == "hype-training-1" and meta["rasters"] == "packed"
    assert arrays["x_bits"].dtype == np.uint8 and arrays["x_bits"].shape == (4, 24, 1250)


def test_priors_are_probabilities_beside_the_same_rasters(shards):
    packed, prior = ShardDataset(str(shards / "packed")), ShardDataset(str(shards / "prior"), priors=True)
    assert len(packed) == len(prior)
    for i in range(len(prior)):
        a, b = packed[i], prior[i]
        for k in ("x", "e", "y", "agent_positions", "ego_future"):
            assert torch.equal(a[k], b[k]), (i, k)
        for k in ("prior", "prior_plain"):
            p = b[k]
            assert p.shape == (30, 100, 100) and p.dtype == torch.float32
            assert p.min() >= 0 and p.max() <= 1 and p.max() > 0.5  # the agents' boxes now, near 1
            assert torch.allclose(p * 255, torch.round(p * 255), atol=1e-3)  # the stored bytes / 255
        # the prior lies on the agents' current boxes at the first step, as the target does
        assert (b["prior"][0][b["y"][0] > 0] > 0).float().mean() > 0.9
    with pytest.raises(ValueError, match="--prior"):
        ShardDataset(str(shards / "packed"), priors=True)


def test_batches_and_proposal_only_items(shards):
    ds = ShardDataset(str(shards / "packed"))
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4)))
    assert batch["x"].shape == (4, 26, 100, 100) and batch["agent_positions"].shape == (4, 50, 11, 2)
    assert len(batch["file"]) == 4
    light = ShardDataset(str(shards / "packed"), rasters=False)[0]
    assert "x" not in light and light["lanes"].shape == (100, 4)


def test_bad_files_are_named(shards, tmp_path):
    good = sorted(os.listdir(shards / "packed"))[0]
    data = (shards / "packed" / good).read_bytes()
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.safetensors"):
        Shard(str(cut))
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x05\x00\x00\x00\x00\x00\x00\x00{oops")
    with pytest.raises(ValueError, match="junk.safetensors"):
        Shard(str(junk))
    with pytest.raises(ValueError):
        ShardDataset(str(tmp_path / "nothing-here"))
