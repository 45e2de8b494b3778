#!/usr/bin/env python3
"""Plug your own occupancy model, written in Python, into hype's search.

    python3 examples/python/my_model.py [FILE.xml]       (the package installed, or PYTHONPATH=build/python)

The model here is a few lines of numpy: every other road user drives on at its current speed and
heading, drawn as a disc of its half-length on the ego-centric grid, step by step. A PyTorch network
plugs in the same way: it gets the rasters inputs["x"] (C, H, W) and inputs["e"] (the proposal's, T, H,
W) as read-only float32 arrays (torch.from_numpy(np.array(...)) takes them), and returns a (T, H, W)
float32 array of probabilities. The planner checks the shape, dtype and values and raises ValueError
naming what is wrong.
"""

import pathlib
import sys

import numpy as np

import hype

DEFAULT_SCENE = pathlib.Path(hype.bundled_scenes_dir) / "USA_Lanker-1_1_T-1.xml"  # the bundled scene


class DiscOccupancy:
    """Constant-velocity discs. Called once per proposal with a dict of the case's arrays."""

    def __init__(self):
        self.calls = 0

    def __call__(self, inputs):
        self.calls += 1
        case, g = inputs["case"], inputs["grid"]
        steps, dt = inputs["steps"], inputs["dt"]
        scene = case.scene
        # Cell centers of the ego-centric grid (ego frame).
        xs = g["x_min"] + (np.arange(g["cols"]) + 0.5) * g["resolution"]
        ys = g["y_min"] + (np.arange(g["rows"]) + 0.5) * g["resolution"]
        occ = np.zeros((steps, g["rows"], g["cols"]), np.float32)
        x0, y0, h0 = case.ego_frame
        for i in case.others:
            a = scene.agents[i]
            x, y, heading, speed, _ = a.track[case.step - a.first_step]
            t = np.arange(1, steps + 1) * dt
            world = np.stack([x + np.cos(heading) * speed * t, y + np.sin(heading) * speed * t], axis=1)
            centers = case.to_ego(world)
            r = 0.5 * a.length
            for k, (cx, cy) in enumerate(centers):
                c0, c1 = np.searchsorted(xs, [cx - r, cx + r])
                r0, r1 = np.searchsorted(ys, [cy - r, cy + r])
                if c0 >= c1 or r0 >= r1:
                    continue  # off the grid
                dx = xs[c0:c1][None, :] - cx
                dy = ys[r0:r1][:, None] - cy
                occ[k, r0:r1, c0:c1] = np.maximum(occ[k, r0:r1, c0:c1], (dx * dx + dy * dy <= r * r).astype(np.float32))
        return occ


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    scene = hype.read_commonroad(argv[0] if argv else DEFAULT_SCENE)
    ego = scene.choose_ego()
    case = scene.make_case(ego, scene.planning_steps(ego)[0])
    route = case.logged_route()
    cfg = hype.PlannerConfig()

    model = DiscOccupancy()
    planners = hype.Planner(cfg, occupancy=model), hype.Planner(cfg)
    for p in planners:
        p.plan(case, route)  # the first cycle sizes the buffers; the second is the one timed
    mine, builtin = (p.plan(case, route) for p in planners)
    print(f"{scene.id}: ego {case.ego_id} at step {case.step}; the Python model was called {model.calls} times")
    for name, res in (("python discs", mine), ("hype constant velocity", builtin)):
        m = hype.evaluate_open_loop(case, res)
        end = res.plan[-1]
        print(f"  {name:24s} plan ends at ({end[1]:5.1f}, {end[2]:5.1f}) m, {end[4]:4.1f} m/s; cost {res.cost:7.3f}; "
              f"occupancy stage {1e3 * res.timings['occupancy']:6.1f} ms; collision {'yes' if m['collision'] else 'no'}")


if __name__ == "__main__":
    main()
