"""Smoke training on the bundled scenes (no real training in CI): both scripts run two steps, write
weights hype's C++ loader reads (hype_predict scores them), resume from their checkpoints, and run under
torchrun with two processes (DistributedDataParallel over gloo)."""
import json
import os
import shutil
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
# Debian 12's torchrun (torch 1.13 on Python 3.11) fails to parse its default --redirects/--tee value 0;
# any single stream works.
TORCHRUN_FIX = ["--redirects", "2", "--tee", "2"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}


@pytest.fixture(scope="module")
def data(hype_export, bundled_scenes, tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    for part, shard in (("train", "0/2"), ("val", "1/2")):
        subprocess.run([hype_export, bundled_scenes, "--out", str(out / part), "--stride", "30", "--shard", shard,
                        "--max-cases", "8", "--quiet"], check=True, capture_output=True)
    return out


def train(script, data, out, *extra, launcher=None):
    cmd = (launcher or [sys.executable]) + [os.path.join(HERE, script), "--train", str(data / "train"), "--val",
                                           str(data / "val"), "--out", str(out), "--quiet", *extra]
    run = subprocess.run(cmd, capture_output=True, text=True, env=ENV, cwd=HERE)
    assert run.returncode == 0, run.stdout + run.stderr
    return run


def history(path):
    with open(path) as f:
        return [json.loads(line) for line in f]


def test_unet_smoke_training_loads_in_cpp_and_resumes(data, tmp_path, hype_predict, bundled_scenes):
    train("train_unet.py", data, tmp_path, "--epochs", "1", "--max-steps", "2", "--batch", "2", "--max-val", "4")
    w = tmp_path / "unet-realtime.safetensors"
    assert w.exists() and (tmp_path / "unet-realtime.ckpt").exists()
    assert len(history(tmp_path / "unet-realtime.history.jsonl")) == 1
    run = subprocess.run([hype_predict, bundled_scenes, "--max-cases", "1", "--quiet", "--unet-weights", str(w)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "U-Net (conditioned on the logged ego)" in run.stdout, run.stderr
    # Resume: one more epoch, the history continues.
    run = train("train_unet.py", data, tmp_path, "--epochs", "2", "--max-steps", "2", "--batch", "2", "--max-val", "4", "--resume")
    assert "resumed" in run.stdout
    h = history(tmp_path / "unet-realtime.history.jsonl")
    assert [e["epoch"] for e in h] == [0, 1]


def test_prior_unet_smoke_training_loads_in_cpp(hype_export, bundled_scenes, tmp_path, hype_predict):
    # Shards with the constant-velocity prior, a U-Net that corrects it, and hype's C++ running it.
    for part, shard in (("train", "0/2"), ("val", "1/2")):
        subprocess.run([hype_export, bundled_scenes, "--out", str(tmp_path / part), "--stride", "30", "--shard", shard,
                        "--max-cases", "4", "--prior", "--quiet"], check=True, capture_output=True)
    train("train_unet.py", tmp_path, tmp_path / "out", "--epochs", "1", "--max-steps", "2", "--batch", "2", "--max-val", "2",
          "--prior")
    w = tmp_path / "out" / "unet-realtime-prior.safetensors"
    assert w.exists()
    run = subprocess.run([hype_predict, bundled_scenes, "--max-cases", "1", "--quiet", "--unet-weights", str(w)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "U-Net (conditioned on the logged ego)" in run.stdout, run.stderr
    # Trained raising only: the metadata says so (hype's C++ then floors the head too), the network's
    # output is sigmoid(max(head, 0) + logit(P)), never below the clamped prior.
    train("train_unet.py", tmp_path, tmp_path / "raise", "--epochs", "1", "--max-steps", "2", "--batch", "2",
          "--max-val", "2", "--prior", "--raise-only")
    w = tmp_path / "raise" / "unet-realtime-prior-raise.safetensors"
    sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "nn")]
    import torch
    from hype_data import ShardDataset, read_safetensors
    from unet import EgoUNet, prior_logit
    arrays, meta = read_safetensors(str(w))
    assert meta["prior_correction"] == "raise_only" and meta["prior"] == "constant-velocity"
    net = EgoUNet(in_channels=int(meta["in_channels"]), ego_channels=int(meta["ego_channels"]),
                  out_channels=int(meta["out_channels"]), widths=tuple(int(v) for v in meta["widths"].split(",")),
                  prior=True, raise_only=True)
    net.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in arrays.items()})
    it = ShardDataset(str(tmp_path / "val"), priors=True)[0]
    with torch.no_grad():
        feats = net.encode(it["x"][None])
        y = net.decode_coarse(feats, it["e"][None], it["prior"][None])
        head = net.head_logits(feats, it["e"][None])
    assert (head < 0).any()  # the floor matters for these weights
    p = it["prior"][None]  # the shards' rasters are at the network's resolution already
    assert torch.allclose(y, torch.sigmoid(head.clamp(min=0) + prior_logit(p)), atol=1e-6)
    assert (y >= p.clamp(1e-3, 1 - 1e-3) - 1e-6).all()
    run = subprocess.run([hype_predict, bundled_scenes, "--max-cases", "1", "--quiet", "--unet-weights", str(w)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "U-Net (conditioned on the logged ego)" in run.stdout, run.stderr
    bad = subprocess.run([sys.executable, os.path.join(HERE, "train_unet.py"), "--train", str(tmp_path / "train"), "--val",
                          str(tmp_path / "val"), "--out", str(tmp_path / "bad"), "--raise-only"],
                         capture_output=True, text=True, env=ENV, cwd=HERE)
    assert bad.returncode != 0 and "--raise-only" in bad.stderr


def test_proposal_smoke_training_loads_in_cpp(data, tmp_path, hype_predict, bundled_scenes):
    # The shipped recipe's decoder: residuals on the ego's constant velocity.
    train("train_proposal.py", data, tmp_path, "--epochs", "1", "--max-steps", "2", "--batch", "4", "--velocity-prior")
    w = tmp_path / "proposal-realtime.safetensors"
    assert w.exists()
    sys.path.insert(0, HERE)
    from hype_data import read_safetensors
    meta = read_safetensors(str(w))[1]
    assert meta["velocity_prior"] == "true" and meta["selected_by"] == "min_fde"
    run = subprocess.run([hype_predict, bundled_scenes, "--max-cases", "1", "--quiet", "--proposal-weights", str(w)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "proposal-net" in run.stdout, run.stderr
    h = history(tmp_path / "proposal-realtime.history.jsonl")
    assert h[0]["min_fde_3"] > 0 and h[0]["top1_fde"] > 0


def test_proposal_epoch_selection_adds_the_top1_error_unless_asked_not_to():
    sys.path.insert(0, HERE)
    from train_proposal import selection_score
    m = {"min_fde_3": 1.5, "top1_fde": 2.75, "min_fde_1": 2.5}
    assert selection_score(m, 3, "min_fde+top1") == pytest.approx(4.25)
    assert selection_score(m, 3, "min_fde") == pytest.approx(1.5)
    assert selection_score(m, 1, "min_fde") == pytest.approx(2.5)
    # The epoch with the better sum wins even with a worse minFDE_3 (epochs 4 and 6 of the model card's rerun).
    e4, e6 = {"min_fde_3": 1.5721, "top1_fde": 2.8557}, {"min_fde_3": 1.5699, "top1_fde": 2.9088}
    assert selection_score(e4, 3, "min_fde+top1") < selection_score(e6, 3, "min_fde+top1")
    assert selection_score(e6, 3, "min_fde") < selection_score(e4, 3, "min_fde")


def test_two_processes_with_torchrun(data, tmp_path):
    torchrun = shutil.which("torchrun")
    if not torchrun:
        pytest.skip("no torchrun")
    train("train_unet.py", data, tmp_path, "--epochs", "1", "--max-steps", "2", "--batch", "2", "--max-val", "2",
          launcher=[torchrun, "--standalone", "--nproc_per_node", "2", *TORCHRUN_FIX])
    assert (tmp_path / "unet-realtime.safetensors").exists()
