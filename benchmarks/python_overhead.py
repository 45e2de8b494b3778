#!/usr/bin/env python3
"""What calling the planner from Python costs beyond the C++ cycle (docs/python.md).

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_overhead.py build/python/hype_plan_dump [N]

Plans the bundled scene N times (default 200) with hype's preset and the rule-based plug-ins three ways,
in one run on one core: the C++ planner alone (hype_plan_dump --bench: the median of the planner's own
cycle time), and from Python (the median wall time of Planner.plan, which includes the conversion of
the result; and the median of the same planner's own cycle time, measured inside C++). Prints the
medians and the ratios.
"""

import pathlib
import statistics
import subprocess
import sys
import time

import hype

SCENE = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "commonroad" / "USA_Lanker-1_1_T-1.xml"


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    exe, n = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 200
    out = subprocess.run([exe, str(SCENE), "hype", "0", "--bench", str(n)], check=True, capture_output=True, text=True).stdout
    cpp = float(out.split("median_total_s")[1])

    scene = hype.read_commonroad(SCENE)
    ego = scene.choose_ego()
    case = scene.make_case(ego, scene.planning_steps(ego)[0])
    route = case.logged_route()
    planner = hype.Planner(hype.PlannerConfig())
    planner.plan(case, route)
    wall, inner = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        res = planner.plan(case, route)
        plan = res.plan  # the arrays a caller reads
        costs = res.costs
        wall.append(time.perf_counter() - t0)
        inner.append(res.timings["total"])
    assert plan.shape[0] > 0 and costs.shape[0] > 0
    py_wall, py_inner = statistics.median(wall), statistics.median(inner)
    print(f"C++ alone (hype_plan_dump):        median cycle {1e3 * cpp:.3f} ms")
    print(f"Python, Planner.plan wall time:    median {1e3 * py_wall:.3f} ms  ({py_wall / cpp:.3f} x the C++ cycle)")
    print(f"Python, the cycle inside C++:      median {1e3 * py_inner:.3f} ms  ({py_inner / cpp:.3f} x)")
    print(f"binding overhead per call: {1e6 * (py_wall - py_inner):.1f} us ({100 * (py_wall / py_inner - 1):.2f} % of the cycle)")


if __name__ == "__main__":
    main()
