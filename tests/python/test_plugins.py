"""Python callables as the proposal model and the occupancy model."""

import numpy as np
import pytest

import hype


def reference(case, route, seed=3):
    cfg = hype.PlannerConfig()
    cfg.search.iterations = 60
    cfg.seed = seed
    planner = hype.Planner(cfg)
    res = planner.plan(case, route)
    occ = [np.array(planner.occupancy(k)) for k in range(len(res.candidates))]
    return cfg, res, occ


def test_python_plugins_returning_the_cpp_models_outputs_give_the_cpp_plan(case, route):
    cfg, ref, occ = reference(case, route)
    seen = {}

    def proposals(inputs):
        seen["proposal_inputs"] = inputs
        traj = np.stack([c.proposal[:, 1:] for c in ref.candidates])  # (K, T+1, 6) ego frame
        return traj, np.array([c.score for c in ref.candidates])

    calls = []

    def occupancy(inputs):
        k = len(calls)
        calls.append(inputs)
        np.testing.assert_array_equal(inputs["proposal"], ref.candidates[k].proposal)
        return occ[k]

    got = hype.Planner(cfg, proposals=proposals, occupancy=occupancy).plan(case, route)
    np.testing.assert_array_equal(got.plan, ref.plan)
    np.testing.assert_array_equal(got.costs, ref.costs)
    assert got.best == ref.best and len(calls) == len(ref.candidates)

    # What the proposal model was given.
    p = seen["proposal_inputs"]
    assert p["k"] == cfg.proposals and p["steps"] == cfg.search.horizon and p["dt"] == cfg.search.dt
    assert p["history"].shape == (cfg.layout.history_steps + 1, 5)
    np.testing.assert_allclose(p["history"][-1, :3], [0.0, 0.0, 0.0], atol=1e-9)  # ego frame
    assert p["route"].ndim == 2 and p["route"].shape[1] == 2 and p["case"] is case
    # What the occupancy model was given: the rasters as read-only views, the grid, the steps.
    o = calls[0]
    g = cfg.layout.grid
    assert o["x"].shape == (2 * (cfg.layout.history_steps + 1) + 4, g.rows, g.cols) and o["x"].dtype == np.float32
    assert o["e"].shape == (cfg.layout.future_steps, g.rows, g.cols) and not o["e"].flags.writeable
    assert o["grid"] == {"rows": g.rows, "cols": g.cols, "resolution": g.resolution, "x_min": g.x_min, "y_min": g.y_min}
    assert o["steps"] == cfg.search.horizon and o["case"] is case


def test_a_python_occupancy_changes_the_plan(case, route):
    cfg, ref, _ = reference(case, route)
    g = cfg.layout.grid
    wall = np.zeros((cfg.search.horizon, g.rows, g.cols), np.float32)
    # A wall across the grid from 15 m ahead on: the plan must stop before it (the rule-based plan
    # drives through).
    c0 = int((15.0 - g.x_min) / g.resolution)
    wall[:, :, c0:] = 1.0
    got = hype.Planner(cfg, occupancy=lambda inputs: wall).plan(case, route)
    assert got.plan[:, 1].max() < 15.0 < ref.plan[:, 1].max()


def test_bad_plugin_outputs_are_refused_with_clear_errors(case, route):
    cfg = hype.PlannerConfig()
    cfg.search.iterations = 10
    g = cfg.layout.grid
    shape = (cfg.search.horizon, g.rows, g.cols)

    def planner_with(occ):
        return hype.Planner(cfg, occupancy=lambda inputs: occ)

    with pytest.raises(ValueError, match="float32"):
        planner_with(np.zeros(shape)).plan(case, route)
    with pytest.raises(ValueError, match="shape"):
        planner_with(np.zeros((3, 4, 5), np.float32)).plan(case, route)
    bad = np.zeros(shape, np.float32)
    bad[2, 3, 4] = np.nan
    with pytest.raises(ValueError, match=r"element \(2, 3, 4\)"):
        planner_with(bad).plan(case, route)
    bad[2, 3, 4] = 1.5
    with pytest.raises(ValueError, match="probability"):
        planner_with(bad).plan(case, route)
    with pytest.raises(ValueError, match="numpy array"):
        planner_with([0.0]).plan(case, route)

    def proposals_with(traj, scores=None):
        return hype.Planner(cfg, proposals=lambda inputs: traj if scores is None else (traj, scores))

    n = cfg.search.horizon + 1
    with pytest.raises(ValueError, match="float64"):
        proposals_with(np.zeros((1, n, 4), np.float32)).plan(case, route)
    with pytest.raises(ValueError, match="shape"):
        proposals_with(np.zeros((1, 5, 4))).plan(case, route)
    with pytest.raises(ValueError, match="shape"):
        proposals_with(np.zeros((9, n, 4))).plan(case, route)  # more than K
    t = np.zeros((1, n, 4))
    t[0, 4, 1] = np.inf
    with pytest.raises(ValueError, match=r"element \(0, 4, 1\)"):
        proposals_with(t).plan(case, route)
    t = np.zeros((1, n, 4))
    t[:, :, 0] = 5.0
    with pytest.raises(ValueError, match="does not start at the ego"):
        proposals_with(t).plan(case, route)
    with pytest.raises(ValueError, match="scores"):
        proposals_with(np.zeros((2, n, 4)), np.zeros(3)).plan(case, route)
    # A standing proposal is fine.
    res = proposals_with(np.zeros((1, n, 4))).plan(case, route)
    assert res.candidates[0].label == "python proposal 0"


def test_an_exception_in_a_plugin_reaches_the_caller_and_the_planner_goes_on(case, route):
    class Boom(RuntimeError):
        pass

    fail = [True]

    def occupancy(inputs):
        if fail[0]:
            raise Boom("model crashed")
        return np.zeros((inputs["steps"], inputs["grid"]["rows"], inputs["grid"]["cols"]), np.float32)

    cfg = hype.PlannerConfig()
    cfg.search.iterations = 10
    planner = hype.Planner(cfg, occupancy=occupancy)
    with pytest.raises(Boom, match="model crashed"):
        planner.plan(case, route)
    fail[0] = False
    res = planner.plan(case, route)
    assert res.plan.shape == (cfg.search.horizon + 1, 7)
    assert planner.occupancy_model == "python" and planner.proposals == "lane-following"
