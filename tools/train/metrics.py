"""Prediction metrics for training-time validation: the definitions of include/hype/eval/prediction.hpp
(hype::score_proposals, hype::occupancy_metrics), in numpy. test_metrics.py checks that both give the
same numbers on the same arrays (through `hype_predict --score`).

Proposals (HiVT / Argoverse): of the k best-scored proposals (stable order: ties keep the earlier), the
mode with the smallest final displacement is the best mode (ties: the better-scored); minADE_k and
minFDE_k are its errors, a miss when that FDE exceeds 2 m. Top-1 ADE/FDE: the best-scored proposal's.

Occupancy (Waymo occupancy-flow metrics), accumulated per future step over every cell added:
PR-AUC over the 100 thresholds {-1e-7, 1/99, ..., 98/99, 1 + 1e-7} (a cell is predicted occupied when
p > threshold) with the interpolation of tf.keras.metrics.AUC(curve="PR"); soft-IoU sum(p y) /
(sum(p) + sum(y) - sum(p y)) (0 without occupied cells); ECE over 15 equal bins of p; Brier mean (p - y)^2.
Truth y is occupied where >= 0.5.
"""
from __future__ import annotations

import numpy as np

THRESHOLDS = np.array([-1e-7] + [i / 99 for i in range(1, 99)] + [1.0 + 1e-7])
ECE_BINS = 15


def score_proposals(proposals, scores, truth, k: int, miss_threshold: float = 2.0) -> dict:
    """proposals [B, K, T, 2] (future steps 1..T), scores [B, K], truth [B, T, 2]: per-sample arrays
    min_ade, min_fde, miss, top1_ade, top1_fde (each [B]) and best [B] (index of the best mode)."""
    p = np.asarray(proposals, np.float64)
    s = np.asarray(scores, np.float64)
    y = np.asarray(truth, np.float64)
    if p.ndim != 4 or p.shape[-1] != 2 or s.shape != p.shape[:2] or y.shape != (p.shape[0], p.shape[2], 2):
        raise ValueError("proposals [B, K, T, 2], scores [B, K] and truth [B, T, 2] disagree")
    if k < 1 or p.shape[1] == 0 or p.shape[2] == 0:
        raise ValueError("need k >= 1, at least one proposal and one step")
    if not (np.isfinite(p).all() and np.isfinite(s).all() and np.isfinite(y).all()):
        raise ValueError("non-finite proposals, scores or truth")
    err = np.hypot(p[..., 0] - y[:, None, :, 0], p[..., 1] - y[:, None, :, 1])  # [B, K, T]
    ade, fde = err.mean(-1), err[..., -1]
    order = np.argsort(-s, axis=1, kind="stable")[:, : min(k, p.shape[1])]  # best-scored first
    rows = np.arange(p.shape[0])[:, None]
    j = np.argmin(fde[rows, order], axis=1)  # the first minimum: the better-scored on ties
    best = order[np.arange(p.shape[0]), j]
    b = np.arange(p.shape[0])
    return {"min_ade": ade[b, best], "min_fde": fde[b, best], "miss": fde[b, best] > miss_threshold,
            "top1_ade": ade[b, order[:, 0]], "top1_fde": fde[b, order[:, 0]], "best": best}


class OccupancyMetrics:
    """Accumulates predicted probabilities against truth per future step (1-based), like
    hype::occupancy_metrics."""

    def __init__(self, steps: int):
        if not 1 <= steps <= 10000:
            raise ValueError("steps must be in [1, 10000]")
        n = len(THRESHOLDS)
        self.pos_at = np.zeros((steps, n), np.int64)
        self.neg_at = np.zeros((steps, n), np.int64)
        self.cells = np.zeros(steps, np.int64)
        self.occupied = np.zeros(steps, np.int64)
        self.sum_py = np.zeros(steps)
        self.sum_p = np.zeros(steps)
        self.sq_err = np.zeros(steps)
        self.bin_n = np.zeros((steps, ECE_BINS), np.int64)
        self.bin_p = np.zeros((steps, ECE_BINS))
        self.bin_y = np.zeros((steps, ECE_BINS))

    @property
    def steps(self) -> int:
        return len(self.cells)

    def add(self, step: int, predicted, truth) -> None:
        if not 1 <= step <= self.steps:
            raise ValueError("step out of range")
        p = np.asarray(predicted, np.float32).astype(np.float64).ravel()
        t = np.asarray(truth, np.float32).ravel()
        if p.shape != t.shape:
            raise ValueError("prediction and truth differ in size")
        if not ((p >= 0.0) & (p <= 1.0)).all():
            raise ValueError("a probability outside [0, 1] or NaN")
        if not np.isfinite(t).all():
            raise ValueError("truth is not finite")
        y = t >= 0.5
        s = step - 1
        below = np.searchsorted(THRESHOLDS, p, side="left")  # thresholds strictly below p
        self.pos_at[s] += np.bincount(below[y], minlength=len(THRESHOLDS))
        self.neg_at[s] += np.bincount(below[~y], minlength=len(THRESHOLDS))
        self.cells[s] += p.size
        self.occupied[s] += int(y.sum())
        self.sum_py[s] += p[y].sum()
        self.sum_p[s] += p.sum()
        self.sq_err[s] += ((p - y) ** 2).sum()
        b = np.minimum(ECE_BINS - 1, np.floor(p * ECE_BINS).astype(np.int64))
        self.bin_n[s] += np.bincount(b, minlength=ECE_BINS)
        self.bin_p[s] += np.bincount(b, weights=p, minlength=ECE_BINS)
        self.bin_y[s] += np.bincount(b, weights=y.astype(np.float64), minlength=ECE_BINS)

    def step(self, step: int) -> dict:
        s = step - 1
        out = {"pr_auc": 0.0, "soft_iou": 0.0, "ece": 0.0, "brier": 0.0, "cells": int(self.cells[s]),
               "occupied": int(self.occupied[s])}
        if self.cells[s] == 0:
            return out
        n = float(self.cells[s])
        denom = self.sum_p[s] + self.occupied[s] - self.sum_py[s]
        out["soft_iou"] = float(self.sum_py[s] / denom) if self.occupied[s] > 0 and denom > 0 else 0.0
        out["brier"] = float(self.sq_err[s] / n)
        used = self.bin_n[s] > 0
        nb = self.bin_n[s][used].astype(np.float64)
        out["ece"] = float((nb / n * np.abs(self.bin_y[s][used] / nb - self.bin_p[s][used] / nb)).sum())
        out["pr_auc"] = self._pr_auc(s)
        return out

    def mean(self) -> dict:
        rows = [self.step(t) for t in range(1, self.steps + 1) if self.cells[t - 1] > 0]
        out = {k: 0.0 for k in ("pr_auc", "soft_iou", "ece", "brier")}
        if rows:
            for k in out:
                out[k] = float(np.mean([r[k] for r in rows]))
        out["cells"] = int(sum(r["cells"] for r in rows))
        out["occupied"] = int(sum(r["occupied"] for r in rows))
        return out

    def _pr_auc(self, s: int) -> float:
        # tp[i], fp[i]: cells predicted occupied at threshold i, i.e. with more than i thresholds below p.
        tp = np.concatenate([np.cumsum(self.pos_at[s][::-1])[::-1][1:], [0]]).astype(np.float64)
        fp = np.concatenate([np.cumsum(self.neg_at[s][::-1])[::-1][1:], [0]]).astype(np.float64)
        total = float(self.occupied[s])
        if total <= 0:
            return 0.0
        dtp = tp[:-1] - tp[1:]
        p0, p1 = tp[:-1] + fp[:-1], tp[1:] + fp[1:]
        dp = p0 - p1
        area = 0.0
        for i in range(len(dtp)):  # bucket by bucket, in the C++ order (the sum's rounding matches)
            if dp[i] <= 0.0:
                continue
            slope = dtp[i] / dp[i]
            intercept = tp[i + 1] - slope * p1[i]
            ratio = p0[i] / p1[i] if p0[i] > 0 and p1[i] > 0 else 1.0
            area += slope * (dtp[i] + intercept * np.log(ratio)) / total
        return float(area)
