"""hype: hybrid motion planning with ego proposal-conditioned predictions.

The planner is hype's C++ core (a header-only C++20 library); this package binds it with pybind11.
Read a CommonRoad file, make a planning case, plan, and get numpy arrays back::

    import hype
    scene = hype.read_commonroad("USA_Lanker-1_1_T-1.xml")
    ego = scene.choose_ego()
    case = scene.make_case(ego, scene.planning_steps(ego)[0])
    planner = hype.Planner(hype.PlannerConfig())
    result = planner.plan(case, case.logged_route())
    result.plan          # (N, 7) float64: t, x, y, heading, speed, acceleration, steering (ego frame)
    planner.occupancy(result.best)   # (T, H, W) float32, read-only, no copy

docs/python.md is the guide; the .pyi stubs next to this file give the types.
"""

from ._hype import (  # noqa: F401
    Agent,
    Candidate,
    Case,
    CostConfig,
    Footprint,
    GridSpec,
    InputLayout,
    ParseError,
    PlanningProblem,
    PlanResult,
    Planner,
    PlannerConfig,
    RolloutNoise,
    Route,
    Scene,
    SearchConfig,
    VehicleConfig,
    commonroad_bicycle,
    commonroad_solution_xml,
    default_models_dir,
    evaluate_open_loop,
    parse_commonroad,
    read_commonroad,
    write_commonroad_solution,
)

__all__ = [
    "Agent", "Candidate", "Case", "CostConfig", "Footprint", "GridSpec", "InputLayout", "ParseError",
    "PlanningProblem", "PlanResult", "Planner", "PlannerConfig", "RolloutNoise", "Route", "Scene",
    "SearchConfig", "VehicleConfig", "commonroad_bicycle", "commonroad_solution_xml", "default_models_dir",
    "evaluate_open_loop", "parse_commonroad", "read_commonroad", "write_commonroad_solution",
]
