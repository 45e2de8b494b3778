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


def test_proposal_smoke_training_loads_in_cpp(data, tmp_path, hype_predict, bundled_scenes):
    # The shipped recipe's decoder: residuals on the ego's constant velocity.
    train("train_proposal.py", data, tmp_path, "--epochs", "1", "--max-steps", "2", "--batch", "4", "--velocity-prior")
    w = tmp_path / "proposal-realtime.safetensors"
    assert w.exists()
    sys.path.insert(0, HERE)
    from hype_data import read_safetensors
    assert read_safetensors(str(w))[1]["velocity_prior"] == "true"
    run = subprocess.run([hype_predict, bundled_scenes, "--max-cases", "1", "--quiet", "--proposal-weights", str(w)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "proposal-net" in run.stdout, run.stderr
    h = history(tmp_path / "proposal-realtime.history.jsonl")
    assert h[0]["min_fde_3"] > 0 and h[0]["top1_fde"] > 0


def test_two_processes_with_torchrun(data, tmp_path):
    torchrun = shutil.which("torchrun")
    if not torchrun:
        pytest.skip("no torchrun")
    train("train_unet.py", data, tmp_path, "--epochs", "1", "--max-steps", "2", "--batch", "2", "--max-val", "2",
          launcher=[torchrun, "--standalone", "--nproc_per_node", "2", *TORCHRUN_FIX])
    assert (tmp_path / "unet-realtime.safetensors").exists()
