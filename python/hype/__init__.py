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

The tools' runs are here too, with the tools' own numbers: ``hype.evaluate(paths)`` (hype_evaluate's
open loop) and ``hype.simulate(paths)`` (hype_simulate's closed loop) return their rows and tables as
numpy arrays.

docs/python.md is the guide; the .pyi stubs next to this file give the types.
"""

import os as _os
import pathlib as _pathlib
import sys as _sys
import time as _time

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
    evaluate_open_loop,
    parse_commonroad,
    read_commonroad,
    read_scene,
    write_commonroad_solution,
)
from . import _hype

# The shipped weights and the bundled scenes: inside the installed package when it has them
# (pip install .), else the source tree the extension was built from (a build tree).
_here = _pathlib.Path(__file__).resolve().parent
if (_here / "models").is_dir() and (_here / "data" / "commonroad").is_dir():
    _hype._use_package_data(_here / "models" / "ngsim-realtime", _here / "data" / "commonroad")
default_models_dir = _hype._models_dir()
"""The folder of the shipped trained weights (models/ngsim-realtime; its README.md is the model card)."""
bundled_scenes_dir = _hype._scenes_dir()
"""The folder of the bundled CommonRoad scenes (the tools' default input)."""


class _Progress:
    """A progress display: tqdm when it is installed, else one line on stderr, redrawn at most every
    half second when stderr is a terminal and every 10 % otherwise. ``show=False``: nothing."""

    def __init__(self, unit, show):
        self.unit, self.show, self.bar, self.last, self.shown = unit, show, None, 0.0, -1

    def __call__(self, done, total, label):
        if not self.show:
            return
        if self.bar is None:
            try:
                from tqdm import tqdm  # optional
                self.bar = tqdm(total=total, unit=self.unit, file=_sys.stderr)
            except ImportError:
                self.bar = False
        if self.bar:
            self.bar.n = done
            self.bar.set_postfix_str(label, refresh=False)
            self.bar.refresh()
            if done >= total:
                self.bar.close()
            return
        now = _time.monotonic()
        tty = _sys.stderr.isatty()
        tenth = (10 * done) // total if total else 10
        if done < total and ((tty and now - self.last < 0.5) or (not tty and tenth == self.shown)):
            return
        self.last, self.shown = now, tenth
        if tty:
            _sys.stderr.write(f"\r{done}/{total} {self.unit} {label[:40]:<40}" + ("\n" if done >= total else ""))
        else:
            _sys.stderr.write(f"{done}/{total} {self.unit} {label}\n")
        _sys.stderr.flush()


def _progress(unit, progress):
    """progress: True (the display), False or None (nothing), or a callable (done, total, label)."""
    return progress if callable(progress) else _Progress(unit, bool(progress))


def _paths(paths):
    if paths is None:
        return [bundled_scenes_dir]
    if isinstance(paths, (str, bytes, _os.PathLike)):
        return [_os.fsdecode(paths)]
    return [_os.fsdecode(p) for p in paths]


def evaluate(paths=None, methods=None, *, config=None, paper=False, seed=None, threads=None, stride=10,
             max_cases=0, max_cases_per_file=0, baselines=True, ablations=False, oracle_ablations=False,
             learned=None, strict=False, progress=True):
    """hype_evaluate's open-loop run over CommonRoad files or folders (default: the bundled scenes).

    The methods are the tool's: the paper's comparison, the oracle and scored variants and PDM-Closed
    (``baselines=False``: HYPE and its oracle variants only), ``ablations``, ``oracle_ablations``, and
    with ``learned`` (True: the shipped networks, or a folder of weights) the learned methods; ``methods``
    keeps those named (ValueError for a name the run does not have). ``config`` is a PlannerConfig
    (default hype's preset; ``paper=True``: the paper's), ``seed`` and ``threads`` override its own.

    Returns a dict: ``cases`` (a column per field of hype_evaluate's --csv, one row per planned case and
    method, the log replay first), ``failures`` (the cases a method could not plan, with the error),
    ``summary`` (the columns of --summary-csv, per group: each site, then "all") and ``skipped`` (files
    that could not be read, with the message; ``strict=True`` raises instead). The numbers are the tool's,
    computed by the same C++ code; the GIL is released while it runs.
    """
    if learned is True:
        learned = default_models_dir
    return _hype._evaluate(_paths(paths), list(methods or []), config, paper, seed, threads, stride, max_cases,
                           max_cases_per_file, baselines, ablations, oracle_ablations,
                           None if learned in (None, False) else _os.fsdecode(learned), strict,
                           _progress("cases", progress))


def simulate(paths=None, methods=("log-replay", "constant-velocity", "idm-lane-following", "hype"), *,
             modes=("non-reactive",), config=None, history_s=2.0, min_episode_s=5.0, max_episode_s=15.0,
             step_deadline_s=0.0, max_episodes=0, models_dir=None, strict=False, progress=True):
    """hype_simulate's closed-loop run over CommonRoad files or folders (default: the bundled scenes).

    ``methods`` are hype_simulate's names (log-replay, constant-velocity, idm-lane-following,
    proposal-only, hype, hype-paper, pdm-closed, hype-scored, the oracle and learned methods, ...);
    ``modes`` any of "non-reactive" and "reactive"; the lengths are hype_simulate's --history,
    --min-episode, --max-episode and --step-deadline; ``config`` the PlannerConfig of HYPE's methods.

    Returns a dict: ``episodes`` (a column per field of hype_simulate's --csv, one row per episode, method
    and mode), ``summary`` (the tool's tables: per mode, group and method, the mean score, the at-fault
    share and each metric's mean over the episodes that did not fail) and ``skipped``. The GIL is released
    while it runs.
    """
    if isinstance(methods, str):
        methods = [methods]
    if isinstance(modes, str):
        modes = [modes]
    return _hype._simulate(_paths(paths), list(methods), list(modes), config, history_s, min_episode_s, max_episode_s,
                           step_deadline_s, max_episodes, _os.fsdecode(models_dir or default_models_dir), strict,
                           _progress("episodes", progress))


__all__ = [
    "Agent", "Candidate", "Case", "CostConfig", "Footprint", "GridSpec", "InputLayout", "ParseError",
    "PlanningProblem", "PlanResult", "Planner", "PlannerConfig", "RolloutNoise", "Route", "Scene",
    "SearchConfig", "VehicleConfig", "commonroad_bicycle", "commonroad_solution_xml", "default_models_dir",
    "evaluate_open_loop", "parse_commonroad", "read_commonroad", "read_scene", "write_commonroad_solution",
    "bundled_scenes_dir", "evaluate", "simulate",
]
