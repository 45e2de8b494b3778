"""Property tests (Hypothesis) of the Python boundary: every entry point that takes arrays from Python.

The entry points: Case.to_ego(xy), evaluate_open_loop(case, plan), commonroad_solution_xml and
write_commonroad_solution (plan arrays), the outputs of Python callables plugged in as the proposal
model and the occupancy model, and the list fields of PlannerConfig (brake_offsets, stop_decels).
There is no constructor of scenes or agents from arrays: scenes come from CommonRoad XML only.

Each test draws arrays of many dtypes (float64, float32, float16, longdouble, big-endian and
metadata-tagged float64, integers, bool, complex, object, strings, timedelta), shapes and ranks (0-d,
empty, wrong trailing dimension, a huge read-only broadcast first dimension), layouts (Fortran order,
strided slices at an offset, negative strides, transposed, read-only), and NaN, inf, 1e300 and
denormal values, and checks one property: the call either succeeds with a valid result (the same as
for a C-contiguous copy: strided arrays are read as they are) or raises ValueError (TypeError only
where pybind11 itself refuses a Python type) with the message the pure-Python oracle below predicts,
naming the argument and the first offending element in C order. Any other exception (SystemError,
RuntimeError, IndexError, ...) fails the test; a crash kills pytest.

Deterministic (derandomize=True, no example database) and short: about 18 s on the 2-vCPU VM.
"""

import math
import subprocess
import sys
import tempfile
import textwrap
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("hypothesis")

from hypothesis import HealthCheck, event, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import hype  # noqa: E402

from conftest import SCENE_FILE  # noqa: E402


def fast(n):
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        print_blob=False,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


# --- arrays ---------------------------------------------------------------------------------------

NICE = st.floats(-60.0, 60.0, allow_nan=False, allow_infinity=False, width=64)
SPECIAL = [math.nan, -math.nan, math.inf, -math.inf, 1e300, -1e300, 1.7e308, -1.7e308, 5e-324, -0.0]
F64_META = np.dtype("f8", metadata={"unit": "m"})  # float64 all the same (numpy: == np.float64)
DTYPES = [
    np.float64, np.float64, np.float64, np.float64, F64_META, np.dtype(">f8"), np.float32, np.float16,
    np.longdouble, np.int64, np.int32, np.uint8, np.bool_, np.complex128, object, "U8", "S8", "m8[s]",
]


def _cast(draw, a, dtype):
    """The float64 array `a` as `dtype` (ints without NaN, complex with a drawn imaginary part, object
    arrays with a drawn foreign element)."""
    dt = np.dtype(dtype)
    with np.errstate(all="ignore"):
        if dt.kind in "iubmM":
            safe = np.where(np.isfinite(a), np.clip(a, -100.0, 100.0), 0.0).round()
            if dt.kind in "ub":
                safe = np.abs(safe)
            return safe.astype(dt)
        if dt.kind == "c":
            return a.astype(dt) + 1j * draw(st.sampled_from([0.0, 1.0, math.nan]))
        if dt.kind == "O":
            b = np.empty(a.shape, object)
            for i, x in enumerate(a.flat):
                b.flat[i] = float(x)
            if b.size and draw(st.booleans()):
                b.flat[draw(st.integers(0, b.size - 1))] = draw(st.sampled_from([None, "1.0", 2j, (1.0, 2.0), 7]))
            return b
        return a.astype(dt)


@st.composite
def values(draw, shape, nice=NICE, special=SPECIAL):
    """A float64 array of `shape`: drawn `nice` values, and up to three `special` ones at drawn places."""
    a = np.array(draw(hnp.arrays(np.float64, shape, elements=nice, fill=nice)), dtype=np.float64)
    if a.size:
        for _ in range(draw(st.integers(0, 3))):
            a.flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from(special))
    return a


LAYOUTS = ["c", "c", "f", "sliced", "reversed", "transposed"]


def relayout(a, how, readonly=False):
    """An array with the values of `a` in another memory layout."""
    if how == "f":
        b = a.copy(order="F")
    elif how == "sliced" and a.ndim:
        big = np.zeros(tuple(2 * s + 1 for s in a.shape), a.dtype)
        sl = tuple(slice(1, None, 2) for _ in a.shape)  # an offset start and stride 2 on every axis
        big[sl] = a
        b = big[sl]
    elif how == "reversed" and a.ndim:
        sl = (slice(None, None, -1),) * a.ndim
        b = a[sl].copy()[sl]  # negative strides on every axis
    elif how == "transposed":
        b = a.T.copy().T
    else:
        b = a.copy(order="C")
    assert b.shape == a.shape and b.dtype == a.dtype
    if readonly:
        b.setflags(write=False)
    return b


@st.composite
def laid_out(draw, a):
    return relayout(a, draw(st.sampled_from(LAYOUTS)), draw(st.booleans()))


class ArrayLike:
    """Not a numpy array, but convertible to one (as a torch tensor is)."""

    def __init__(self, a):
        self.a = a

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.a, dtype)


FOREIGN = [None, 1.0, "xy", {"a": 1}, [[0.0, 0.0]], ((0.0,) * 7,) * 31, ArrayLike(np.zeros((31, 7)))]


@st.composite
def table_arrays(draw, good_cols, rows, huge_rows=0):
    """Arrays for a (N, C) argument: mostly the right rank and width, else any shape, rank or dtype;
    sometimes a huge read-only broadcast (zero strides) of one row."""
    if huge_rows and draw(st.integers(0, 9)) == 0:
        cols = draw(st.sampled_from(good_cols))
        row = draw(values((1, cols)))
        return np.broadcast_to(row, (huge_rows, cols))
    kind = draw(st.sampled_from(["good"] * 5 + ["cols", "rank", "empty"]))
    if kind == "good":
        shape = (draw(rows), draw(st.sampled_from(good_cols)))
    elif kind == "cols":
        shape = (draw(rows), draw(st.integers(0, 9)))
    elif kind == "rank":
        shape = draw(hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=5))
    else:
        shape = draw(st.sampled_from([(0, good_cols[0]), (3, 0), (0,), (0, 0, 0)]))
    a = draw(values(shape))
    a = _cast(draw, a, draw(st.sampled_from([np.float64] * 8 + DTYPES)))
    return draw(laid_out(a))


def first_bad(mask):
    """The index of the first True of `mask` in C order, or None."""
    idx = np.argwhere(mask)
    return tuple(int(i) for i in idx[0]) if len(idx) else None


def element(idx):
    return "element (" + ", ".join(str(i) for i in idx) + ")"


def call(fn, *args, **kw):
    """(result, None) or (None, the ValueError or TypeError); any other exception fails the test."""
    try:
        return fn(*args, **kw), None
    except (ValueError, TypeError) as e:
        return None, e


def outcome(expected):
    """Hypothesis statistics (pytest --hypothesis-show-statistics): which refusal, or accepted."""
    event("accepted" if expected is None else "refused: " + expected.split("(")[0].strip())


def check_refusal(err, expected, arg):
    """`err` is the ValueError the oracle expects: its message names the argument and `expected`."""
    assert err is not None, f"accepted, expected a refusal: {expected}"
    assert type(err) in (ValueError, hype.ParseError), f"{type(err).__name__}: {err}"
    msg = str(err)
    assert arg in msg and expected in msg, f"{msg!r} should name {arg!r} and {expected!r}"


@pytest.fixture(scope="module")
def problem_case(scene):
    return scene.problem_case(0, vehicle_type=2)


# --- Case.to_ego --------------------------------------------------------------------------------


def to_ego_oracle(xy):
    """What Case.to_ego refuses: anything but an (N, 2) array of real numbers (float or integer
    dtype; lists are read as numpy reads them) without NaN or infinity."""
    try:
        a = np.asarray(xy)
    except ValueError:
        return "expected"
    if a.dtype.kind not in "fiu":
        return "dtype"
    if a.ndim != 2 or a.shape[1] != 2:
        return "shape"
    with np.errstate(all="ignore"):
        bad = first_bad(~np.isfinite(a.astype(np.float64)))
    return element(bad) if bad else None


@fast(400)
@given(xy=table_arrays([2], st.integers(0, 6), huge_rows=200_000) | st.sampled_from(FOREIGN))
@example(xy=np.array([[None, 1.0]], dtype=object))  # was read as NaN and returned NaN
@example(xy=np.array([[1.0 + 2.0j, 0.0]]))  # the imaginary part was dropped
@example(xy=np.array([["1e3", "2"]]))  # strings were parsed as numbers
@example(xy=np.array([[True, False]]))  # bools were read as 1.0 and 0.0
@example(xy=np.array([[np.nan, 0.0], [0.0, np.inf]]))  # NaN went through
@example(xy=np.array([[0.0, 0.0], [np.longdouble("1e400"), 0.0]]))  # finite, but not as a float64
@example(xy=[[1.0, 2.0], [3.0]])  # ragged
def test_to_ego_maps_real_points_or_refuses_naming_the_element(case, xy):
    with np.errstate(over="ignore"):  # numpy's cast of a longdouble beyond float64 warns
        got, err = call(case.to_ego, xy)
    expected = to_ego_oracle(xy)
    outcome(expected)
    if expected is not None:
        check_refusal(err, expected, "to_ego: xy")
        if expected == "shape":
            assert f"got {np.asarray(xy).shape}" in str(err)
        return
    assert err is None, err
    a = np.asarray(xy).astype(np.float64)
    assert got.shape == a.shape and got.dtype == np.float64 and got.flags.c_contiguous
    assert not np.isnan(got).any()
    x0, y0, h0 = case.ego_frame
    c, s = math.cos(h0), math.sin(h0)
    dx, dy = a[:, 0] - x0, a[:, 1] - y0
    with np.errstate(all="ignore"):
        want = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    if isinstance(xy, np.ndarray) and xy.dtype == np.float64:  # a C-contiguous copy reads the same
        np.testing.assert_array_equal(case.to_ego(np.ascontiguousarray(xy)), got)


# --- plan arrays: evaluate_open_loop and the CommonRoad solution writer -----------------------------


def plan_oracle(plan):
    """What the plan-array readers refuse (states_from_array in python/src/common.hpp): a non-array,
    a dtype other than float64, a shape other than (N, 4..7), a NaN or infinity after the time column."""
    if not isinstance(plan, np.ndarray):
        return "numpy array"
    if plan.dtype != np.float64:
        return "float64"
    if plan.ndim != 2 or not 4 <= plan.shape[1] <= 7:
        return "shape"
    bad = first_bad(~np.isfinite(plan[:, 1:]))
    return element((bad[0], bad[1] + 1)) if bad else None


HUGE = 1e307  # beyond, moving a pose into the world frame may overflow (then refused as not finite)


def extreme(plan):
    return bool((np.abs(np.asarray(plan, dtype=np.float64)[:, 1:]) > HUGE).any())


@fast(400)
@given(plan=table_arrays([7, 7, 7, 4, 5, 6], st.sampled_from([31, 31, 40, 30, 0, 1]), huge_rows=100_000)
       | st.sampled_from(FOREIGN))
@example(plan=np.zeros((31, 7)).astype(F64_META))  # float64 tagged with metadata was "not float64"
def test_evaluate_open_loop_reads_plan_arrays_or_refuses_naming_the_element(case, plan):
    got, err = call(hype.evaluate_open_loop, case, plan)
    expected = plan_oracle(plan)
    if expected is None and plan.shape[0] < len(case.future()) + 1:
        expected = f"the plan has {plan.shape[0]} poses, need {len(case.future()) + 1}"
    outcome(expected)
    if expected is not None:
        arg = "evaluate_open_loop" if expected.startswith("the plan") else "evaluate_open_loop: plan"
        check_refusal(err, expected, arg)
        if expected == "shape":
            assert f"got {plan.shape}" in str(err)
        return
    if err is not None and extreme(plan):
        check_refusal(err, "NaN or infinite pose", "evaluate_open_loop")
        return
    assert err is None, err
    assert set(got) >= {"collision", "progress", "ade", "fde", "off_road", "collisions"}
    for k, v in got.items():
        assert not (isinstance(v, float) and math.isnan(v)), (k, v)
        if not extreme(plan) and isinstance(v, float):
            assert math.isfinite(v), (k, v)
    assert hype.evaluate_open_loop(case, np.array(plan, order="C")) == got  # layout-blind


@pytest.fixture(scope="module")
def solution_dir():
    with tempfile.TemporaryDirectory() as d:
        yield d


@fast(300)
@given(plan=table_arrays([7, 7, 7, 4, 6], st.sampled_from([31, 31, 1, 0, 5]), huge_rows=5_000)
       | st.sampled_from(FOREIGN),
       write=st.booleans())
def test_the_solution_writer_reads_plan_arrays_or_refuses_naming_the_element(problem_case, solution_dir, plan, write):
    vehicle = hype.commonroad_bicycle(2)
    got, err = call(hype.commonroad_solution_xml, problem_case, plan, vehicle)
    expected = plan_oracle(plan)
    outcome(expected)
    if expected is not None:
        check_refusal(err, expected, "CommonRoad solution: plan")
        if expected == "shape":
            assert f"got {plan.shape}" in str(err)
        return
    if plan.shape[0] == 0:
        check_refusal(err, "the trajectory has no states", "commonroad_solution")
        return
    if err is not None and extreme(plan):
        check_refusal(err, "has a NaN or infinite field", "commonroad_solution")
        return
    assert err is None, err
    states = ET.fromstring(got.encode()).findall("ksTrajectory/ksState")
    assert len(states) == plan.shape[0]
    step0 = problem_case.scene.problems[0].initial_step
    for k, s in enumerate(states[:50]):
        assert int(s.findtext("time")) == step0 + k
        for tag in ("x", "y", "orientation", "velocity", "steeringAngle"):
            assert math.isfinite(float(s.findtext(tag))), (k, tag)
    assert hype.commonroad_solution_xml(problem_case, np.array(plan, order="C"), vehicle) == got
    if write:
        path = f"{solution_dir}/s.xml"
        hype.write_commonroad_solution(path, problem_case, plan, vehicle)
        with open(path, encoding="utf-8") as f:
            assert f.read() == got


# --- Python plug-ins ----------------------------------------------------------------------------


def small_config():
    """A planner that plans in about a millisecond: horizon 10, a 32 x 40 grid of 1 m cells."""
    cfg = hype.PlannerConfig()
    cfg.search.iterations = 5
    cfg.search.horizon = 10
    cfg.layout.future_steps = 10
    g = cfg.layout.grid
    g.rows, g.cols, g.resolution, g.x_min, g.y_min = 32, 40, 1.0, -10.0, -16.0
    cfg.validate()
    return cfg


CFG = small_config()
K, N = CFG.proposals, CFG.search.horizon + 1
T, H, W = CFG.search.horizon, CFG.layout.grid.rows, CFG.layout.grid.cols


def check_plan(res, k, costs_may_be_nan=False):
    assert res.plan.shape == (N, 7) and res.plan.dtype == np.float64 and np.isfinite(res.plan).all()
    assert len(res.candidates) == k and res.costs.shape == (k,) and 0 <= res.best < k
    if not costs_may_be_nan:
        assert not np.isnan(res.costs).any() and not np.isnan(res.nominal_costs).any()


@st.composite
def trajectories(draw):
    """Proposal trajectories: mostly a plausible (K', T+1, 4 or 6) drive from near the ego, with
    drawn defects: a count, length or width out of range, another rank or dtype, a start more than
    1 m away, a NaN, infinite, huge or negative cell."""
    defect = draw(st.sampled_from(["none"] * 6 + ["count", "length", "width", "rank"]))
    kp = draw(st.sampled_from([0, K + 1] if defect == "count" else list(range(1, K + 1))))
    steps = draw(st.sampled_from([N - 1, 1] if defect == "length" else [N, N, N + 1, N + 7]))
    d = draw(st.sampled_from([3, 5, 7] if defect == "width" else [4, 6]))
    a = np.zeros((kp, steps, d))
    if a.size:
        x0 = draw(st.floats(-1.2, 1.2))
        y0 = draw(st.floats(-1.2, 1.2))
        v = draw(st.floats(0.0, 30.0))
        h = draw(st.floats(-0.5, 0.5))
        t = np.arange(steps) * CFG.search.dt
        a[:, :, 0] = x0 + v * t * math.cos(h)
        a[:, :, 1] = y0 + v * t * math.sin(h)
        a[:, :, 2] = h
        if d > 3:
            a[:, :, 3] = v
        for _ in range(draw(st.sampled_from([0, 0, 1, 2]))):
            idx = tuple(draw(st.integers(0, n - 1)) for n in a.shape)
            if draw(st.booleans()) and d > 3:
                idx = idx[:2] + (3,)  # the speed
            a[idx] = draw(st.sampled_from(SPECIAL + [-0.5, -1e-12, -0.0, 1e6]))
    if defect == "rank":
        rank = draw(st.sampled_from(["drop", "add", "scalar"]))
        a = a[0] if rank == "drop" and kp else a[None] if rank == "add" else np.array(0.0)
    dtype = draw(st.sampled_from([np.float64] * 16 + DTYPES))
    return draw(laid_out(_cast(draw, a, dtype)))


@st.composite
def scores_for(draw, kp):
    kind = draw(st.sampled_from(["array"] * 5 + ["length", "scalar", "list"]))
    n = max(kp, 0) if kind != "length" else draw(st.sampled_from([0, kp + 1, max(kp - 1, 0)]))
    if kind == "scalar":
        return np.array(draw(NICE))
    s = draw(values((n,), nice=st.floats(-5.0, 5.0)))
    if kind == "list":
        return s.tolist()
    return draw(laid_out(_cast(draw, s, draw(st.sampled_from([np.float64] * 12 + DTYPES)))))


@st.composite
def proposal_outputs(draw):
    form = draw(st.sampled_from(["bare"] * 5 + ["pair"] * 5 + ["none", "triple", "list", "foreign"]))
    traj = draw(trajectories())
    if form == "bare":
        return traj
    kp = traj.shape[0] if traj.ndim else 0
    if form == "pair":
        return (traj, draw(st.none() | scores_for(kp)))
    if form == "triple":
        return (traj, None, None)
    if form == "list":
        return [traj]
    if form == "foreign":
        return draw(st.sampled_from(FOREIGN[1:]))
    return None


def proposal_oracle(out):
    """What the planner refuses of a proposal model's output (call_python_proposals): the message's
    distinctive part, or None."""
    traj, scores = out, None
    if isinstance(out, tuple):
        if len(out) != 2:
            return "return an array or a (trajectories, scores) pair"
        traj, scores = out
    if not isinstance(traj, np.ndarray):
        return "the trajectories must be a numpy array"
    if traj.dtype != np.float64:
        return "the trajectories must be float64"
    if traj.ndim != 3 or not 1 <= traj.shape[0] <= K or traj.shape[1] < N or traj.shape[2] not in (4, 6):
        return "the trajectories must have shape"
    for i in range(traj.shape[0]):
        for t in range(traj.shape[1]):
            bad = first_bad(~np.isfinite(traj[i, t]))
            if bad:
                return "the trajectories: " + element((i, t, bad[0])) + " is not finite"
            if traj[i, t, 3] < 0:
                return f"speed ({i}, {t}, 3) is negative"
            for j in (0, 1):
                if not abs(traj[i, t, j]) < 1e6:
                    return element((i, t, j)) + " lies farther than 1e6 m from the ego"
        if math.hypot(traj[i, 0, 0], traj[i, 0, 1]) > 1.0:
            return f"proposal {i} does not start at the ego"
    if scores is not None:
        if not isinstance(scores, np.ndarray):
            return "the scores must be a numpy array"
        if scores.dtype != np.float64:
            return "the scores must be float64"
        if scores.ndim != 1 or scores.shape[0] != traj.shape[0]:
            return f"the scores must have shape ({traj.shape[0]},)"
        bad = first_bad(~np.isfinite(scores))
        if bad:
            return f"score {bad[0]} is not finite"
    return None


@fast(800)
@given(out=proposal_outputs())
@example(out=np.zeros((1, N, 4)).astype(F64_META))  # float64 tagged with metadata was "not float64"
def test_proposal_plugin_outputs_are_planned_or_refused_naming_the_element(case, route, out):
    state = {"out": out}
    planner = hype.Planner(CFG, proposals=lambda inputs: state["out"])
    res, err = call(planner.plan, case, route)
    expected = proposal_oracle(out)
    outcome(expected)
    if expected is not None:
        check_refusal(err, expected, "proposal model")
    else:
        assert err is None, err
        traj, scores = out if isinstance(out, tuple) else (out, None)
        kp, d = traj.shape[0], traj.shape[2]
        check_plan(res, kp)
        for i, c in enumerate(res.candidates):
            np.testing.assert_array_equal(c.proposal[:, 1:1 + d], traj[i])  # read as it is, any layout
            np.testing.assert_array_equal(c.proposal[:, 1 + d:], 0.0)
            np.testing.assert_array_equal(c.proposal[:, 0], np.arange(traj.shape[1]) * CFG.search.dt)
            assert c.label == f"python proposal {i}"
            assert c.score == (scores[i] if scores is not None else 1.0 / kp)
    state["out"] = np.zeros((1, N, 4))  # the planner goes on after a refusal
    check_plan(planner.plan(case, route), 1)


def test_a_proposal_near_the_largest_double_is_refused_naming_the_element(case, route):
    """Found by the proposal property: a finite proposal at -1.7e308 m gave a NaN cost (the grid cost's
    deviation term met inf - inf); proposals farther than 1e6 m from the ego are now refused."""
    traj = np.zeros((1, N, 4))
    traj[0, 1, 0] = -1.7e308
    with pytest.raises(ValueError, match=r"element \(0, 1, 0\) lies farther than 1e6 m from the ego"):
        hype.Planner(CFG, proposals=lambda inputs: traj).plan(case, route)


@st.composite
def occupancy_outputs(draw):
    """Occupancy volumes: mostly (T, H, W) float32 probabilities, with drawn defects: another shape,
    rank or dtype, a NaN, infinite, negative (down to -denormal) or above-1 cell; or not an array."""
    if draw(st.integers(0, 11)) == 0:
        return draw(st.sampled_from(FOREIGN + [np.float32(0.5), [[[0.0] * W] * H] * T]))
    wrong = [(T + 1, H, W), (T, W, H), (T, H, W - 1), (T, H), (1, T, H, W), (), (0, H, W)]
    shape = draw(st.sampled_from([(T, H, W)] * 8 + wrong))
    fill = draw(st.sampled_from([0.0, 1.0, 0.5, -0.0, 1e-45]) | st.floats(0.0, 1.0, width=32))
    a = np.full(shape, fill, np.float32)
    if a.size:
        for _ in range(draw(st.integers(0, 3))):
            a.flat[draw(st.integers(0, a.size - 1))] = draw(st.floats(0.0, 1.0, width=32))
        bad = [math.nan, math.inf, -math.inf, -1e-7, float(np.nextafter(np.float32(1), np.float32(2))), 2.0, -1e-45]
        for _ in range(draw(st.sampled_from([0, 0, 1, 2]))):
            a.flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from(bad))
    dtype = draw(st.sampled_from([np.float32] * 10 + [np.float64, np.float16, ">f4", np.dtype("f4", metadata={"u": 1}),
                                                       np.int32, np.bool_, np.complex64, object, "U8"]))
    with np.errstate(all="ignore"):
        a = a.astype(dtype)
    return draw(laid_out(a))


def occupancy_oracle(a):
    if not isinstance(a, np.ndarray):
        return "must be a numpy array"
    if a.dtype != np.float32:
        return "must be float32"
    if a.shape != (T, H, W):
        return f"must have shape ({T}, {H}, {W})"
    bad = first_bad(~((a >= 0) & (a <= 1)))
    return element(bad) if bad else None


@fast(400)
@given(occ=occupancy_outputs())
@example(occ=np.zeros((T, H, W), np.dtype("f4", metadata={"u": 1})))  # float32 with metadata was "not float32"
def test_occupancy_plugin_outputs_are_used_or_refused_naming_the_element(case, route, occ):
    state = {"out": occ}
    seen = []

    def occupancy(inputs):
        x, e, p = inputs["x"], inputs["e"], inputs["proposal"]
        seen.append((x.shape, x.dtype, x.flags.writeable, e.shape, e.dtype, e.flags.writeable,
                     p.shape[1], bool(np.isfinite(p).all()), bool(np.isfinite(x).all() and np.isfinite(e).all())))
        return state["out"]

    planner = hype.Planner(CFG, occupancy=occupancy)
    res, err = call(planner.plan, case, route)
    # What hype gave the plug-in: read-only float32 rasters and a finite (N, 7) proposal.
    ch = 2 * (CFG.layout.history_steps + 1) + 4
    for s in seen:
        want = ((ch, H, W), np.float32, False, (CFG.layout.future_steps, H, W), np.float32, False, 7, True, True)
        assert s == want, s
    expected = occupancy_oracle(occ)
    outcome(expected)
    if expected is not None:
        check_refusal(err, expected, "occupancy model: the result")
        if expected.startswith("element"):
            assert "is not a probability in [0, 1]" in str(err)
    else:
        assert err is None, err
        check_plan(res, K)
        for k in range(K):
            view = planner.occupancy(k)
            assert view.shape == (T, H, W) and not view.flags.writeable
            np.testing.assert_array_equal(view, occ)  # copied as it is, any layout
    state["out"] = np.zeros((T, H, W), np.float32)  # the planner goes on after a refusal
    check_plan(planner.plan(case, route), K)


class PluginError(Exception):
    pass


class PluginBaseError(BaseException):
    pass


EXCEPTIONS = [PluginError, PluginBaseError, ValueError, TypeError, RuntimeError, IndexError, KeyError,
              ZeroDivisionError, MemoryError, RecursionError, KeyboardInterrupt, SystemExit, hype.ParseError]


@fast(60)
@given(exc_type=st.sampled_from(EXCEPTIONS), which=st.sampled_from(["proposals", "occupancy"]),
       at=st.integers(0, K - 1), threads=st.sampled_from([1, 2]))
def test_an_exception_of_a_plugin_reaches_the_caller_as_raised(case, route, exc_type, which, at, threads):
    cfg = small_config()
    cfg.threads = threads
    raised = []
    calls = [0]

    def plugin(inputs):
        n = calls[0]
        calls[0] += 1
        if not raised and n == (0 if which == "proposals" else at):
            raised.append(exc_type(f"plug-in failed at call {n}"))
            raise raised[0]
        if which == "proposals":
            return np.zeros((K, N, 4))
        return np.full((T, H, W), 0.25, np.float32)

    planner = hype.Planner(cfg, **{which: plugin})
    with pytest.raises(exc_type) as info:
        planner.plan(case, route)
    assert info.value is raised[0]
    res = planner.plan(case, route)  # the planner goes on
    check_plan(res, K)
    if which == "occupancy":
        np.testing.assert_array_equal(planner.occupancy(K - 1), 0.25)


def test_a_plugin_calling_back_into_its_planner_is_refused_not_deadlocked():
    """plan() holds the planner's lock while a plug-in runs: a plug-in that calls its own planner's
    plan() or occupancy() deadlocked the interpreter. Run in a child process so a regression hangs
    only the child."""
    code = textwrap.dedent(f"""
        import numpy as np, hype
        scene = hype.read_commonroad({str(SCENE_FILE)!r})
        ego = scene.choose_ego()
        case = scene.make_case(ego, scene.planning_steps(ego)[0])
        route = case.logged_route()
        cfg = hype.PlannerConfig()
        cfg.search.iterations = 5
        box = {{}}
        for how in ("occupancy", "plan"):
            def occ(inputs):
                p = box["p"]
                return np.array(p.occupancy(0) if how == "occupancy" else p.plan(case, route))
            box["p"] = hype.Planner(cfg, occupancy=occ)
            try:
                box["p"].plan(case, route)
            except ValueError as e:
                print(how, "refused:", e)
            box["p"] = hype.Planner(cfg)
            box["p"].plan(case, route)
    """)
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("a plug-in calling its own planner deadlocked")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and all("refused:" in s and "plug-in" in s for s in lines), r.stdout


# --- PlannerConfig list fields ----------------------------------------------------------------------

COMPLEX_WARNING = getattr(np, "exceptions", np).ComplexWarning


@fast(300)
@given(field=st.sampled_from(["brake_offsets", "stop_decels"]),
       value=st.one_of(
           table_arrays([1], st.integers(0, 18)).map(lambda a: a[:, 0] if a.ndim == 2 and a.shape[1] else a),
           st.lists(st.floats(-25.0, 5.0) | st.sampled_from(SPECIAL), max_size=18)))
def test_config_list_fields_take_real_sequences_and_validate_refuses_the_rest(case, route, field, value):
    cfg = small_config()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, err = call(setattr, cfg, field, value)
    if err is not None:  # pybind11's list caster refuses the type (strings, None, a 0-d array, ...)
        assert isinstance(err, TypeError), err
        return
    stored = getattr(cfg, field)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = [float(x) for x in value]
    assert len(stored) == len(want) and all(a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(stored, want))
    if isinstance(value, np.ndarray) and value.dtype.kind == "c" and value.size:
        # pybind11 reads numpy complex scalars through __float__: not silent, numpy warns.
        assert any(issubclass(w.category, COMPLEX_WARNING) for w in caught)
    ok = len(stored) <= 16 and all(math.isfinite(b) and -20.0 <= b < 0.0 for b in stored)
    _, err = call(cfg.validate)
    if ok:
        assert err is None, err
        check_plan(hype.Planner(cfg).plan(case, route), K)
    else:
        check_refusal(err, f"planner_config.{field}", field)
        check_refusal(call(hype.Planner, cfg)[1], f"planner_config.{field}", field)
