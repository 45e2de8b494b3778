"""Type stubs of the hype package (the C++ extension hype._hype). docs/python.md is the guide."""

import os
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
F32 = npt.NDArray[np.float32]
PathLike = Union[str, os.PathLike[str]]

default_models_dir: os.PathLike[str]
bundled_scenes_dir: os.PathLike[str]

class ParseError(ValueError):
    """A file or document could not be read; the message names the file and element."""

# --- scenes ---------------------------------------------------------------------------------------

class Agent:
    """A road user of a scene (read-only view that keeps its scene alive)."""
    id: int
    cls: str
    type: str
    is_static: bool
    can_be_ego: bool
    length: float
    width: float
    first_step: int
    last_step: int
    @property
    def track(self) -> F64:
        """(N, 5): x, y, heading, speed, acceleration (NaN where absent), world frame."""

class PlanningProblem:
    id: int
    initial: F64
    initial_step: int
    goal_lanes: List[int]

class Scene:
    id: str
    source: str
    dt: float
    steps: int
    lanes: int
    agents: List[Agent]
    problems: List[PlanningProblem]
    format_version: str
    def problem_case(self, problem: int = 0, vehicle_type: int = 2, history: int = 10, future: int = 30) -> Case:
        """The case of planning problem `problem` on a copy of the scene with its vehicle added."""
    def agent_index(self, id: int) -> int: ...
    def ego_candidates(self) -> List[int]: ...
    def choose_ego(self) -> int: ...
    def planning_steps(self, ego: int, history: int = 10, future: int = 30, stride: int = 10) -> List[int]: ...
    def make_case(self, ego: int, step: int, history: int = 10, future: int = 30) -> Case: ...

def read_scene(path: PathLike, dt: float = 0.1) -> Scene:
    """The file as the tools read it: refused without lanelets or obstacles, resampled to dt."""

def read_commonroad(path: PathLike) -> Scene:
    """Reads a CommonRoad scenario (2018b or 2020a); raises ParseError."""

def parse_commonroad(xml: str, name: str = "<string>") -> Scene: ...

class Route:
    points: F64
    length: float
    lanes: List[int]

class Case:
    """A planning case: the ego at a step with its logged history and future."""
    scene: Scene
    ego: int
    ego_id: int
    step: int
    others: List[int]
    ego_frame: Tuple[float, float, float]
    def history(self, frame: str = "world") -> F64:
        """(H+1, 5): x, y, heading, speed, acceleration; frame 'world' or 'ego'."""
    def future(self, frame: str = "world") -> F64: ...
    def logged_route(self, min_length: float = 120.0) -> Route: ...
    @property
    def problem(self) -> Optional[int]:
        """The planning problem's id for a case of Scene.problem_case, else None."""
    def problem_route(self, min_length: float = 120.0) -> Route: ...
    def to_ego(self, xy: npt.ArrayLike) -> F64: ...

# --- configuration --------------------------------------------------------------------------------

class _Config:
    def __init__(self) -> None: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __eq__(self, other: object) -> bool: ...

class GridSpec(_Config):
    rows: int
    cols: int
    resolution: float
    x_min: float
    y_min: float

class InputLayout(_Config):
    grid: GridSpec
    history_steps: int
    future_steps: int
    marking_width: float

class SearchConfig(_Config):
    iterations: int
    time_budget_s: float
    horizon: int
    dt: float
    steps_per_level: int
    exploration: float
    widening_k: float
    widening_gamma: float
    cost_scale: float
    mean_weight: float

class Footprint(_Config):
    length: float
    width: float
    center_offset: float

class CostConfig(_Config):
    alpha: float
    beta: float
    footprint: Footprint
    outside_occupancy: float
    deviation_cap: float
    off_road_weight: float
    contact_weight: float
    contact_inset: float

class VehicleConfig(_Config):
    wheelbase: float
    rear_to_reference: float
    accel_min: float
    accel_max: float
    max_steer: float
    max_steer_rate: float
    max_jerk: float
    max_speed: float

class RolloutNoise(_Config):
    accel_sd: float
    steer_sd: float

class PlannerConfig(_Config):
    proposals: int
    search: SearchConfig
    cost: CostConfig
    vehicle: VehicleConfig
    accel_step: float
    steer_step: float
    perturbation_levels: int
    noise: RolloutNoise
    layout: InputLayout
    rasterize: bool
    use_ego_size: bool
    max_map_distance: float
    tie_margin: float
    footprint_margin: float
    contact_clearance: float
    brake_offsets: List[float]
    stop_decels: List[float]
    stop_jerk: float
    hold_fallback: bool
    path_steering: bool
    refine_margin: float
    tie_nominal: bool
    lane_change_margin: float
    cycle_budget_s: float
    seed: int
    threads: int
    @staticmethod
    def preset(name: str) -> PlannerConfig:
        """'hype' (the default) or 'paper'."""
    def validate(self) -> None: ...

# --- planning -------------------------------------------------------------------------------------

class Candidate:
    label: str
    score: float
    proposal: F64
    refined: F64
    cost: float
    nominal_cost: float
    stopped: bool
    nodes: int

class PlanResult:
    plan: F64
    """(N, 7): t, x, y, heading, speed, acceleration, steering, ego frame."""
    best: int
    cost: float
    candidates: List[Candidate]
    costs: F64
    nominal_costs: F64
    timings: Dict[str, float]
    def world_plan(self, case: Case) -> F64: ...

ProposalModel = Callable[[Dict[str, Any]], Union[F64, Tuple[F64, F64]]]
OccupancyModel = Callable[[Dict[str, Any]], F32]

class Planner:
    def __init__(
        self,
        config: PlannerConfig = ...,
        *,
        proposals: Union[str, ProposalModel] = "lane-following",
        occupancy: Union[str, OccupancyModel] = "constant-velocity",
        models_dir: Optional[PathLike] = None,
    ) -> None: ...
    @staticmethod
    def from_preset(name: str, seed: int = 0) -> Planner:
        """'hype', 'rule-based', 'paper' or 'learned'."""
    def plan(self, case: Case, route: Route) -> PlanResult: ...
    @property
    def config(self) -> PlannerConfig: ...
    @property
    def proposals(self) -> str: ...
    @property
    def occupancy_model(self) -> str: ...
    def occupancy(self, k: int) -> F32:
        """(T, H, W) read-only view of candidate k's occupancy in the last plan (no copy)."""

def evaluate_open_loop(case: Case, plan: Union[PlanResult, F64]) -> Dict[str, Any]: ...

# --- CommonRoad solutions -------------------------------------------------------------------------

def commonroad_bicycle(vehicle_type: int = 2, base: VehicleConfig = ..., max_steer_rate: float = 0.2) -> VehicleConfig:
    """The bicycle whose plans are KS trajectories of CommonRoad vehicle type 1, 2 or 3 at its center."""

def commonroad_solution_xml(
    case: Case,
    plan: Union[PlanResult, F64],
    vehicle: VehicleConfig,
    *,
    vehicle_type: int = 2,
    cost_function: str = "SM1",
    computation_time: Optional[float] = None,
    date: Optional[str] = None,
    processor_name: Optional[str] = None,
) -> str: ...

def write_commonroad_solution(
    path: PathLike,
    case: Case,
    plan: Union[PlanResult, F64],
    vehicle: VehicleConfig,
    *,
    vehicle_type: int = 2,
    cost_function: str = "SM1",
    computation_time: Optional[float] = None,
    date: Optional[str] = None,
    processor_name: Optional[str] = None,
) -> None: ...

# --- the tools' runs ------------------------------------------------------------------------------

Columns = Dict[str, np.ndarray]
Progress = Union[bool, None, Callable[[int, int, str], Any]]

def evaluate(paths: Union[PathLike, List[PathLike], None] = None, methods: Optional[List[str]] = None, *,
             config: Optional[PlannerConfig] = None, paper: bool = False, seed: Optional[int] = None,
             threads: Optional[int] = None, stride: int = 10, max_cases: int = 0, max_cases_per_file: int = 0,
             baselines: bool = True, ablations: bool = False, oracle_ablations: bool = False,
             learned: Union[bool, PathLike, None] = None, strict: bool = False,
             progress: Progress = True) -> Dict[str, Any]:
    """hype_evaluate's open loop: {"cases": Columns, "failures": Columns, "summary": Columns, "skipped": list}."""

def simulate(paths: Union[PathLike, List[PathLike], None] = None,
             methods: Union[str, List[str], Tuple[str, ...]] = ("log-replay", "constant-velocity", "idm-lane-following", "hype"), *,
             modes: Union[str, List[str], Tuple[str, ...]] = ("non-reactive",), config: Optional[PlannerConfig] = None,
             history_s: float = 2.0, min_episode_s: float = 5.0, max_episode_s: float = 15.0,
             step_deadline_s: float = 0.0, max_episodes: int = 0, models_dir: Optional[PathLike] = None,
             strict: bool = False, progress: Progress = True) -> Dict[str, Any]:
    """hype_simulate's closed loop: {"episodes": Columns, "summary": Columns, "skipped": list}."""
