#!/usr/bin/env python3
"""Plan one HYPE cycle on a CommonRoad file from Python, print the plan and save a picture.

    python3 examples/python/plan_scene.py [FILE.xml] [--step N] [--learned] [--out plan.svg]

(with the package installed: pip install --no-build-isolation .; or from a build tree with
PYTHONPATH=build/python /usr/bin/python3 ...). FILE defaults to the bundled NGSIM scene
USA_Lanker-1_1_T-1.xml (hype.bundled_scenes_dir: tests/data/commonroad, or its copy in the package). The ego is the
agent that travels farthest over the scene; the route follows its logged lanes. --learned plans with the
shipped networks (models/ngsim-realtime) instead of the rule-based plug-ins.
"""

import argparse
import pathlib
import sys

import numpy as np

import hype

DEFAULT_SCENE = pathlib.Path(hype.bundled_scenes_dir) / "USA_Lanker-1_1_T-1.xml"


def box(x, y, heading, length, width):
    """The four corners of an oriented box."""
    c, s = np.cos(heading), np.sin(heading)
    dx = np.array([1, 1, -1, -1]) * length / 2
    dy = np.array([1, -1, -1, 1]) * width / 2
    return np.stack([x + c * dx - s * dy, y + s * dx + c * dy], axis=1)


def save_svg(path, scene, case, route, result):
    """The other road users now (grey), the route (light blue), the proposals (purple), the logged future
    (black) and the plan (red), world frame, 60 m around the ego."""
    x0, y0, _ = case.ego_frame
    size, scale = 120.0, 6.0

    def pt(x, y):
        return f"{(x - x0 + size / 2) * scale:.1f},{(size / 2 - (y - y0)) * scale:.1f}"

    def polyline(xy, color, width):
        pts = " ".join(pt(x, y) for x, y in xy)
        return f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="{width}"/>'

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{size * scale:.0f}" height="{size * scale:.0f}">',
             '<rect width="100%" height="100%" fill="white"/>', polyline(route.points, "#9ecae1", 8)]
    for i in case.others:
        a = scene.agents[i]
        s = a.track[case.step - a.first_step]
        corners = " ".join(pt(x, y) for x, y in box(s[0], s[1], s[2], a.length, a.width))
        parts.append(f'<polygon points="{corners}" fill="#bbbbbb" stroke="#555555"/>')
    ego = scene.agents[case.ego]
    h = case.history()[-1]
    corners = " ".join(pt(x, y) for x, y in box(h[0], h[1], h[2], ego.length, ego.width))
    parts.append(f'<polygon points="{corners}" fill="#d62728" fill-opacity="0.4" stroke="#d62728"/>')
    frame = case.ego_frame
    c, s = np.cos(frame[2]), np.sin(frame[2])
    for cand in result.candidates:
        p = cand.proposal
        parts.append(polyline(np.stack([frame[0] + c * p[:, 1] - s * p[:, 2], frame[1] + s * p[:, 1] + c * p[:, 2]], 1), "#9467bd", 2))
    parts.append(polyline(case.future()[:, :2], "#000000", 2))
    parts.append(polyline(result.world_plan(case)[:, 1:3], "#d62728", 3))
    parts.append(f'<text x="10" y="20" font-size="14">{scene.id} step {case.step}: plan (red), proposals (purple), '
                 'logged future (black)</text></svg>')
    pathlib.Path(path).write_text("\n".join(parts))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", default=str(DEFAULT_SCENE), help="a CommonRoad scenario (2018b or 2020a)")
    ap.add_argument("--step", type=int, help="the planning step (default: the ego's first)")
    ap.add_argument("--learned", action="store_true", help="plan with the shipped networks")
    ap.add_argument("--out", default="plan.svg", help="the picture to write (SVG)")
    args = ap.parse_args(argv)

    scene = hype.read_commonroad(args.file)
    ego = scene.choose_ego()
    steps = scene.planning_steps(ego)
    if not steps:
        sys.exit(f"{args.file}: the ego has no 1 s of history and 3 s of future")
    case = scene.make_case(ego, args.step if args.step is not None else steps[0])
    route = case.logged_route()
    planner = hype.Planner.from_preset("learned" if args.learned else "hype")
    planner.plan(case, route)  # the first cycle sizes the buffers; the second is the one timed
    result = planner.plan(case, route)

    print(f"{scene.id}: ego {case.ego_id} at step {case.step}, {len(case.others)} other agents, route {route.length:.0f} m")
    for k, c in enumerate(result.candidates):
        mark = "*" if k == result.best else " "
        print(f" {mark} {k} {c.label:34s} score {c.score:.3f}  cost {c.nominal_cost:8.3f} -> {c.cost:7.3f}")
    print("plan every 0.5 s (ego frame): t, x, y, heading, speed, acceleration, steering")
    for row in result.plan[::5]:
        print("  " + "  ".join(f"{v:7.3f}" for v in row))
    m = hype.evaluate_open_loop(case, result)
    print(f"against the logged future: collision {'yes' if m['collision'] else 'no'} "
          f"(at fault: {'yes' if m['at_fault_collision'] else 'no'}), progress {m['progress']:.3f}, "
          f"ADE {m['ade']:.2f} m, FDE {m['fde']:.2f} m")
    t = result.timings
    print("timings: " + ", ".join(f"{k} {1e3 * v:.2f} ms" for k, v in t.items()))
    occ = planner.occupancy(result.best)
    print(f"occupancy of the plan's proposal: {occ.shape} {occ.dtype}, expected occupied area at 3 s "
          f"{occ[-1].sum() * planner.config.layout.grid.resolution ** 2:.1f} m^2")
    save_svg(args.out, scene, case, route, result)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
