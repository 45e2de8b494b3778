"""The planner from Python: arrays, errors, configuration, determinism against the C++ planner,
threads and the GIL."""

import pickle
import subprocess
import threading

import numpy as np
import pytest

import hype

from conftest import SCENE_FILE


def fast_config(**kw):
    cfg = hype.PlannerConfig()
    cfg.search.iterations = 40
    for k, v in kw.items():
        setattr(cfg, k, v)
    return cfg


# --- shapes, dtypes, contiguity ---------------------------------------------------------------------


def test_plan_arrays_have_the_documented_shapes_and_dtypes(case, route):
    planner = hype.Planner(fast_config())
    res = planner.plan(case, route)
    cfg = planner.config
    n = cfg.search.horizon + 1
    assert res.plan.shape == (n, 7) and res.plan.dtype == np.float64 and res.plan.flags.c_contiguous
    np.testing.assert_array_equal(res.plan[:, 0], np.arange(n) * cfg.search.dt)
    np.testing.assert_array_equal(res.plan[0, 1:4], [0.0, 0.0, 0.0])  # ego frame: the ego now at the origin
    assert len(res.candidates) == cfg.proposals
    assert res.costs.shape == (cfg.proposals,) and res.costs.dtype == np.float64
    assert res.costs[res.best] == res.cost == res.candidates[res.best].cost
    np.testing.assert_array_equal(res.plan, res.candidates[res.best].refined)
    np.testing.assert_array_equal(res.nominal_costs, [c.nominal_cost for c in res.candidates])
    for c in res.candidates:
        assert c.proposal.shape[1] == 7 and c.proposal.shape[0] >= n
    t = res.timings
    assert set(t) == {"proposal", "rasterization", "occupancy", "mcts", "total"}
    assert all(v > 0 for v in t.values())
    assert t["total"] >= t["proposal"] + t["rasterization"] + t["occupancy"] + t["mcts"]
    # The world plan is the ego-frame plan moved by the ego frame.
    x0, y0, h0 = case.ego_frame
    w = res.world_plan(case)
    c, s = np.cos(h0), np.sin(h0)
    np.testing.assert_allclose(w[:, 1], x0 + c * res.plan[:, 1] - s * res.plan[:, 2], atol=1e-9)
    np.testing.assert_allclose(w[:, 2], y0 + s * res.plan[:, 1] + c * res.plan[:, 2], atol=1e-9)
    np.testing.assert_array_equal(w[:, 4:], res.plan[:, 4:])


def test_the_occupancy_is_a_read_only_view_without_a_copy(case, route):
    planner = hype.Planner(fast_config())
    res = planner.plan(case, route)
    cfg = planner.config
    g = cfg.layout.grid
    occ = planner.occupancy(res.best)
    assert occ.shape == (cfg.search.horizon, g.rows, g.cols)
    assert occ.dtype == np.float32 and occ.flags.c_contiguous and not occ.flags.writeable
    with pytest.raises(ValueError):
        occ[0, 0, 0] = 1.0
    again = planner.occupancy(res.best)
    assert again.__array_interface__["data"][0] == occ.__array_interface__["data"][0]  # the same memory
    assert 0.0 <= occ.min() and occ.max() <= 1.0 and occ.max() > 0.5  # other cars are on the grid
    del planner
    assert occ.sum() > 0  # the view keeps the planner alive
    with pytest.raises(ValueError, match="candidate 7"):
        hype.Planner(fast_config()).occupancy(7)


def test_metrics_of_the_logged_future_are_perfect(case):
    fut = case.future("ego")
    plan = np.zeros((len(fut) + 1, 7))
    plan[1:, 1:5] = fut[:, :4]
    m = hype.evaluate_open_loop(case, plan)
    assert m["ade"] == pytest.approx(0.0, abs=1e-9) and m["fde"] == pytest.approx(0.0, abs=1e-9)
    assert m["progress"] == pytest.approx(1.0)
    assert not m["at_fault_collision"]
    # A strided (non-contiguous) copy of the same numbers is read the same way.
    wide = np.zeros((plan.shape[0], 14))
    wide[:, ::2] = plan
    assert hype.evaluate_open_loop(case, wide[:, ::2]) == m
    # Standing still makes no progress.
    still = np.zeros_like(plan)
    assert hype.evaluate_open_loop(case, still)["progress"] == pytest.approx(0.0, abs=1e-9)


def test_wrong_arrays_are_refused_with_the_reason(case):
    good = np.zeros((31, 7))
    with pytest.raises(ValueError, match="float64"):
        hype.evaluate_open_loop(case, good.astype(np.float32))
    with pytest.raises(ValueError, match="shape"):
        hype.evaluate_open_loop(case, np.zeros((31, 2)))
    with pytest.raises(ValueError, match="numpy array"):
        hype.evaluate_open_loop(case, [[0.0] * 7] * 31)
    bad = good.copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"element \(5, 2\) is not finite"):
        hype.evaluate_open_loop(case, bad)
    with pytest.raises(ValueError, match="poses"):
        hype.evaluate_open_loop(case, np.zeros((3, 7)))
    with pytest.raises(ValueError, match="frame"):
        case.history("moon")


# --- errors ---------------------------------------------------------------------------------------


def test_errors_map_to_python_exceptions_with_the_cpp_message(tmp_path, scene):
    assert issubclass(hype.ParseError, ValueError)
    missing = tmp_path / "missing.xml"
    with pytest.raises(hype.ParseError, match="missing.xml"):
        hype.read_commonroad(missing)
    bad = tmp_path / "bad.xml"
    bad.write_text("<commonRoad commonRoadVersion='2020a'><lanelet id='x'/></commonRoad>")
    with pytest.raises(hype.ParseError, match="bad.xml"):
        hype.read_commonroad(bad)
    with pytest.raises(hype.ParseError, match="mine"):
        hype.parse_commonroad("<nope", "mine")
    with pytest.raises(ValueError, match="not present"):
        scene.make_case(scene.choose_ego(), 100000)
    with pytest.raises(ValueError, match="no agent with id"):
        scene.agent_index(-5)
    cfg = hype.PlannerConfig()
    cfg.proposals = 0
    with pytest.raises(ValueError, match="planner_config.proposals"):
        hype.Planner(cfg)
    cfg = hype.PlannerConfig()
    cfg.vehicle.wheelbase = float("nan")
    with pytest.raises(ValueError, match="wheelbase"):
        cfg.validate()
    with pytest.raises(ValueError, match="unknown preset"):
        hype.PlannerConfig.preset("fast")
    with pytest.raises(ValueError, match="unknown preset"):
        hype.Planner.from_preset("fast")
    with pytest.raises(ValueError, match="proposals must be"):
        hype.Planner(proposals="magic")
    with pytest.raises(hype.ParseError):
        hype.Planner(proposals="learned", models_dir=str(tmp_path))


# --- configuration --------------------------------------------------------------------------------


def test_the_config_round_trips_through_pickle_and_plans_the_same(case, route):
    cfg = hype.PlannerConfig.preset("paper")
    cfg.search.iterations = 33
    cfg.cost.footprint.length = 4.8
    cfg.layout.grid.rows = 200
    cfg.brake_offsets = [-1.5, -3.0]
    cfg.seed = 99
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back is not cfg
    assert back.search.iterations == 33 and back.cost.footprint.length == 4.8
    assert back.layout.grid.rows == 200 and back.brake_offsets == [-1.5, -3.0] and back.seed == 99
    assert back != hype.PlannerConfig.preset("paper")
    assert hype.PlannerConfig() != hype.PlannerConfig.preset("paper")
    assert hype.PlannerConfig.preset("hype") == hype.PlannerConfig()
    assert "iterations=33" in repr(back)
    # Nested configurations are references into their parent; lists are copies (assign a new one).
    cfg.search.iterations = 34
    assert cfg.search.iterations == 34
    cfg.brake_offsets.append(-9.0)
    assert cfg.brake_offsets == [-1.5, -3.0]
    a = hype.Planner(fast_config(seed=5)).plan(case, route).plan
    b = hype.Planner(pickle.loads(pickle.dumps(fast_config(seed=5)))).plan(case, route).plan
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="unknown field"):
        hype.SearchConfig.__new__(hype.SearchConfig).__setstate__({"iteratoins": 3})


# --- determinism: the C++ planner's plan, bit for bit ----------------------------------------------


def cpp_plan(plan_dump, preset, seed):
    out = subprocess.run([plan_dump, str(SCENE_FILE), preset, str(seed)], check=True, capture_output=True, text=True).stdout
    return [line.split() for line in out.splitlines()]


@pytest.mark.parametrize("preset,seed", [("hype", 0), ("hype", 7), ("paper", 3)])
def test_the_same_seed_gives_the_cpp_planners_plan_bit_for_bit(plan_dump, case, route, preset, seed):
    cfg = hype.PlannerConfig.preset(preset)
    cfg.seed = seed
    py = hype.Planner(cfg).plan(case, route).plan
    cpp = cpp_plan(plan_dump, preset, seed)
    assert len(cpp) == py.shape[0]
    for row, ref in zip(py, cpp):
        assert [float.hex(float(v)) for v in row[1:]] == [float.hex(float.fromhex(v)) for v in ref]


def test_another_seed_gives_another_plan(case, route):
    # The paper's preset takes any improvement of the search (hype's keeps a proposal unless the search
    # lowers its cost by more than refine_margin), so the seed shows in every refined trajectory.
    def paper(seed):
        cfg = hype.PlannerConfig.preset("paper")
        cfg.search.iterations = 40
        cfg.seed = seed
        return hype.Planner(cfg).plan(case, route)

    a, b = paper(1), paper(2)
    assert not all(np.array_equal(x.refined, y.refined) for x, y in zip(a.candidates, b.candidates))


# --- threads and the GIL --------------------------------------------------------------------------


def test_two_python_threads_plan_at_once_and_get_the_sequential_plans(case, route):
    cfgs = [fast_config(seed=s) for s in (11, 12)]
    sequential = [hype.Planner(c).plan(case, route).plan for c in cfgs]
    planners = [hype.Planner(c) for c in cfgs]
    out = [None, None]
    errors = []

    def work(i):
        try:
            for _ in range(3):
                out[i] = planners[i].plan(case, route).plan
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for got, want in zip(out, sequential):
        np.testing.assert_array_equal(got, want)
    # One planner shared by two threads: its plans are serialized, not mixed.
    shared = hype.Planner(cfgs[0])
    results = []
    threads = [threading.Thread(target=lambda: results.append(shared.plan(case, route).plan)) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, sequential[0])


def test_plan_releases_the_gil(case, route):
    cfg = hype.PlannerConfig()
    cfg.search.iterations = 100000  # a cycle of about a second (0.4 s per proposal on the 2-vCPU VM)
    planner = hype.Planner(cfg)
    planner.plan(case, route)  # buffers sized
    started, done = threading.Event(), []

    def work():
        started.set()
        planner.plan(case, route)
        done.append(True)

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    # This thread sleeps a little and then needs the GIL again: it gets it while the plan is still
    # running only when plan() released it.
    threading.Event().wait(0.05)
    during = not done
    t.join()
    assert during, "the main thread could not run while the planner planned: plan() holds the GIL"


# --- presets --------------------------------------------------------------------------------------


def test_the_learned_preset_plans_deterministically(case, route):
    a = hype.Planner.from_preset("learned", seed=4)
    assert a.proposals == "learned" and a.occupancy_model == "learned"
    r1 = a.plan(case, route)
    r2 = hype.Planner.from_preset("learned", seed=4).plan(case, route)
    np.testing.assert_array_equal(r1.plan, r2.plan)
    assert r1.candidates[0].label.startswith("proposal net")
    rb = hype.Planner.from_preset("rule-based")
    assert rb.proposals == "lane-following" and rb.occupancy_model == "constant-velocity"
    assert hype.Planner.from_preset("paper").config == hype.PlannerConfig.preset("paper")
