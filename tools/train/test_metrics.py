"""The Python prediction metrics: hand-computed cases, and the same numbers as the C++ ones
(include/hype/eval/prediction.hpp, through `hype_predict --score`) on the same arrays."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "nn"))
import safetensors_io  # noqa: E402

from metrics import OccupancyMetrics, score_proposals  # noqa: E402


def test_proposals_hand_computed():
    truth = np.array([[[1.0, 0.0], [2.0, 0.0]]])
    a = truth[0] + [0.0, 1.0]  # 1 m off everywhere
    b = truth[0] + [0.0, 3.0]  # 3 m off
    props = np.stack([a, b])[None]
    scores = np.array([[0.2, 0.8]])
    k2 = score_proposals(props, scores, truth, 2)
    assert k2["min_ade"][0] == pytest.approx(1.0) and k2["min_fde"][0] == pytest.approx(1.0)
    assert not k2["miss"][0] and k2["best"][0] == 0
    assert k2["top1_ade"][0] == pytest.approx(3.0) and k2["top1_fde"][0] == pytest.approx(3.0)
    k1 = score_proposals(props, scores, truth, 1)  # only the better-scored b
    assert k1["min_fde"][0] == pytest.approx(3.0) and k1["miss"][0] and k1["best"][0] == 1
    # Ties in FDE go to the better-scored mode; ties in score to the earlier one.
    same = np.stack([a, a])[None]
    assert score_proposals(same, np.array([[0.1, 0.9]]), truth, 2)["best"][0] == 1
    assert score_proposals(same, np.array([[0.5, 0.5]]), truth, 1)["best"][0] == 0
    with pytest.raises(ValueError):
        score_proposals(props, scores[:, :1], truth, 1)
    with pytest.raises(ValueError):
        score_proposals(props * np.nan, scores, truth, 1)


def test_occupancy_hand_computed():
    y = np.array([1.0, 0.0, 0.0, 0.0])
    m = OccupancyMetrics(2)
    m.add(1, y, y)  # perfect
    m.add(2, np.full(4, 0.5), y)  # uninformed
    perfect, half = m.step(1), m.step(2)
    assert perfect["pr_auc"] == pytest.approx(1.0) and perfect["soft_iou"] == pytest.approx(1.0)
    assert perfect["ece"] == 0.0 and perfect["brier"] == 0.0
    assert half["brier"] == pytest.approx(0.25)
    assert half["ece"] == pytest.approx(0.25)  # one bin: mean p 0.5, frequency 0.25
    assert half["soft_iou"] == pytest.approx(0.5 / (2.0 + 1.0 - 0.5))
    assert half["pr_auc"] == pytest.approx(0.25)  # precision 0.25 at every recall
    assert m.mean()["brier"] == pytest.approx(0.125)
    with pytest.raises(ValueError):
        m.add(1, np.array([1.5, 0, 0, 0]), y)
    with pytest.raises(ValueError):
        m.add(3, y, y)


def _random_case(seed: int):
    g = np.random.default_rng(seed)
    B, K, T, H, W = 7, 6, 30, 12, 16
    truth = np.cumsum(g.normal(1.0, 0.3, (B, T, 2)), axis=1).astype(np.float32)
    props = (truth[:, None] + g.normal(0.0, 1.5, (B, K, T, 2)).cumsum(axis=2) * 0.3).astype(np.float32)
    scores = g.random((B, K)).astype(np.float32)
    scores[0, 1] = scores[0, 0]  # a tie
    target = (g.random((B, T, H, W)) < 0.08).astype(np.float32)
    occ = np.clip(0.6 * target + g.random((B, T, H, W)) * 0.5, 0.0, 1.0).astype(np.float32)
    occ[0, 0, 0, :4] = [0.0, 1.0, 0.5, 1.0 / 3.0]  # bin and threshold edges
    occ[1, 3] = 0.0  # a step with no confidence at all
    target[2, 5] = 0.0  # a step with nothing occupied
    return props, scores, truth, occ, target


@pytest.mark.parametrize("seed", [0, 1])
def test_python_and_cpp_metrics_agree(hype_predict, tmp_path, seed):
    props, scores, truth, occ, target = _random_case(seed)
    path = str(tmp_path / "case.safetensors")
    safetensors_io.save({"proposals": torch.from_numpy(props), "scores": torch.from_numpy(scores),
                         "truth": torch.from_numpy(truth), "occupancy": torch.from_numpy(occ),
                         "target": torch.from_numpy(target)}, path)
    run = subprocess.run([hype_predict, "--score", path], capture_output=True, text=True, check=True)
    cpp = json.loads(run.stdout)
    for k in (1, 3, 6):
        py = score_proposals(props, scores, truth, k)
        c = cpp["proposals"][str(k)]
        assert c["min_ade"] == pytest.approx(py["min_ade"].mean(), rel=1e-9)
        assert c["min_fde"] == pytest.approx(py["min_fde"].mean(), rel=1e-9)
        assert c["miss_rate"] == pytest.approx(py["miss"].mean(), abs=1e-12)
        assert c["top1_ade"] == pytest.approx(py["top1_ade"].mean(), rel=1e-9)
        assert c["top1_fde"] == pytest.approx(py["top1_fde"].mean(), rel=1e-9)
    m = OccupancyMetrics(occ.shape[1])
    for b in range(occ.shape[0]):
        for t in range(occ.shape[1]):
            m.add(t + 1, occ[b, t], target[b, t])
    for t in range(occ.shape[1]):
        py, c = m.step(t + 1), cpp["occupancy"]["steps"][t]
        assert (c["cells"], c["occupied"]) == (py["cells"], py["occupied"])
        for key in ("pr_auc", "soft_iou", "ece", "brier"):
            assert c[key] == pytest.approx(py[key], rel=1e-9, abs=1e-12), (t, key)
    for key in ("pr_auc", "soft_iou", "ece", "brier"):
        assert cpp["occupancy"]["mean"][key] == pytest.approx(m.mean()[key], rel=1e-9, abs=1e-12)


def test_cpp_scorer_rejects_bad_arrays(hype_predict, tmp_path):
    path = str(tmp_path / "bad.safetensors")
    safetensors_io.save({"proposals": torch.zeros(2, 3, 5, 2), "scores": torch.zeros(2, 4), "truth": torch.zeros(2, 5, 2)}, path)
    run = subprocess.run([hype_predict, "--score", path], capture_output=True, text=True)
    assert run.returncode == 1 and "disagree" in run.stderr
