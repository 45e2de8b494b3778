"""hype.evaluate and hype.simulate against the tools: the same rows and tables to the last printed digit.

ctest sets HYPE_EVALUATE and HYPE_SIMULATE to the tools' binaries (python/CMakeLists.txt); without them
the comparisons skip. The timing columns are the only ones left out (they are the machine's). Under the
sanitizers (HYPE_SANITIZED, the instrumented build's python.pytest) the comparisons take the first 30
cases and 12 episodes: the whole bundled set is compared in the Release run.
"""

import csv
import math
import os
import pathlib
import shutil
import subprocess
import threading

import numpy as np
import pytest

import hype

BUNDLED = pathlib.Path(hype.bundled_scenes_dir)

# The tools' number formats, column by column (tools/evaluate.cpp, tools/simulate.cpp).
EVALUATE_FORMATS = {"off_road": ".4f", "progress": ".4f", "planned_progress_m": ".3f", "logged_progress_m": ".3f",
                    "ade_m": ".3f", "fde_m": ".3f", "cost": ".5g"}
SUMMARY_FORMATS = {"collision_rate": ".5f", "at_fault_rate": ".5f", "recorded_rate": ".5f", "off_road": ".5f",
                   "progress": ".5f", "ade_m": ".4f", "fde_m": ".4f"}
TIMING = {"proposal_s", "rasterization_s", "occupancy_s", "mcts_s", "total_s", "total_ms", "planner_ms_per_step",
          "simulator_ms_per_step"}
EVAL_METHODS = ["hype", "proposal-only", "idm-lane-following", "pdm-closed", "hype-scored", "hype-oracle"]
SIM_METHODS = ["log-replay", "idm-lane-following", "hype"]
SIM_LENGTHS = dict(history_s=1.0, min_episode_s=1.0, max_episode_s=1.0)  # short episodes: 60 on the bundled scenes
SANITIZED = bool(os.environ.get("HYPE_SANITIZED"))
MAX_CASES, MAX_EPISODES = (30, 12) if SANITIZED else (0, 0)  # 0: all


def tool(name):
    exe = os.environ.get(name)
    if not exe or not os.path.exists(exe):
        pytest.skip(f"{name} (the C++ tool) is not set; run through ctest")
    return exe


def cell(value, fmt):
    """A value as the tool's CSV prints it."""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if math.isnan(value):
            return "nan"
        return format(value, fmt or ".6f")
    return str(value)


def assert_same_table(csv_path, columns, formats):
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    n = len(next(iter(columns.values())))
    assert len(rows) == n, f"{csv_path}: {len(rows)} rows, Python {n}"
    compared = 0
    for name in rows[0].keys():
        if name in TIMING:
            continue
        assert name in columns, f"Python has no column {name}"
        for i, row in enumerate(rows):
            assert cell(columns[name][i], formats.get(name)) == row[name], f"{csv_path}: row {i + 2}, {name}"
        compared += 1
    assert compared >= 10


@pytest.fixture(scope="module")
def evaluated():
    return hype.evaluate(methods=EVAL_METHODS, max_cases=MAX_CASES, progress=False)


def test_evaluate_matches_hype_evaluate(evaluated, tmp_path):
    exe = tool("HYPE_EVALUATE")
    out_csv, summary_csv = tmp_path / "cases.csv", tmp_path / "summary.csv"
    cap = ["--max-cases", str(MAX_CASES)] if MAX_CASES else []
    subprocess.run([exe, "--methods", ",".join(EVAL_METHODS), *cap, "--csv", out_csv, "--summary-csv", summary_csv, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    assert_same_table(out_csv, evaluated["cases"], EVALUATE_FORMATS)
    assert_same_table(summary_csv, evaluated["summary"], SUMMARY_FORMATS)


def test_evaluate_returns_the_cases_and_tables(evaluated):
    cases, summary = evaluated["cases"], evaluated["summary"]
    assert cases["method"].dtype.kind == "U" and cases["at_fault_collision"].dtype == np.bool_
    assert cases["ade_m"].dtype == np.float64 and cases["ego"].dtype == np.int64
    n = len(cases["method"])
    assert all(len(v) == n for v in cases.values())
    # The log first in each case, then the methods asked for in the run's order (hype_evaluate's).
    assert list(cases["method"][: len(EVAL_METHODS) + 1]) == [
        "log-replay", "hype", "proposal-only", "idm-lane-following", "hype-oracle", "hype-scored", "pdm-closed"]
    every = summary["group"] == "all"
    assert int(summary["cases"][every & (summary["method"] == "hype")][0]) == (MAX_CASES or 101)
    if not SANITIZED:
        assert set(summary["group"]) == {"USA_Lanker", "USA_Peach", "USA_US101", "all"}
    assert evaluated["skipped"] == [] and len(evaluated["failures"]) == 0


def test_evaluate_options_are_the_tools(tmp_path):
    with pytest.raises(ValueError, match="no method nope in this run"):
        hype.evaluate(methods=["nope"], progress=False)
    with pytest.raises(ValueError, match="stride"):
        hype.evaluate(stride=0, progress=False)
    with pytest.raises(ValueError, match="not both"):
        hype.evaluate(config=hype.PlannerConfig(), paper=True, progress=False)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        hype.evaluate(tmp_path / "missing", progress=False)
    # The baselines off: HYPE and its oracle variants only; max_cases and one file.
    out = hype.evaluate(BUNDLED / "USA_Lanker-1_1_T-1.xml", baselines=False, max_cases=2, progress=False)
    assert set(out["cases"]["method"]) == {"log-replay", "hype", "hype-oracle", "hype-scored", "hype-scored-oracle"}
    assert len(set(zip(out["cases"]["ego"], out["cases"]["step"]))) == 2


def test_a_bad_file_is_skipped_and_named_or_raised_with_strict(tmp_path):
    shutil.copy2(BUNDLED / "USA_Lanker-1_1_T-1.xml", tmp_path / "USA_Lanker-1_1_T-1.xml")
    (tmp_path / "USA_Bad-1_1_T-1.xml").write_text("<commonRoad><broken")
    out = hype.evaluate(tmp_path, methods=["hype"], max_cases=1, progress=False)
    assert len(out["skipped"]) == 1 and out["skipped"][0]["file"].endswith("USA_Bad-1_1_T-1.xml")
    assert "USA_Bad-1_1_T-1.xml" in out["skipped"][0]["error"]
    assert len(out["cases"]["method"]) == 2
    with pytest.raises(hype.ParseError, match="USA_Bad-1_1_T-1.xml"):
        hype.evaluate(tmp_path, methods=["hype"], max_cases=1, strict=True, progress=False)


def test_simulate_matches_hype_simulate(tmp_path):
    exe = tool("HYPE_SIMULATE")
    out_csv = tmp_path / "episodes.csv"
    subprocess.run([exe, "--methods", ",".join(SIM_METHODS), "--non-reactive", "--reactive", "--history", "1",
                    "--min-episode", "1", "--max-episode", "1", "--max-episodes", str(MAX_EPISODES), "--csv", out_csv, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    out = hype.simulate(methods=SIM_METHODS, modes=("non-reactive", "reactive"), max_episodes=MAX_EPISODES, progress=False,
                        **SIM_LENGTHS)
    assert_same_table(out_csv, out["episodes"], {})
    ep, summary = out["episodes"], out["summary"]
    assert len(ep["method"]) == (MAX_EPISODES or 60) * len(SIM_METHODS) * 2
    if not SANITIZED:
        assert set(ep["file"]) == {p.name for p in BUNDLED.glob("*.xml")}
    # The tables: the mean score over the episodes that ran to the end, per mode, group and method.
    for mode in ("nr", "r"):
        for method in SIM_METHODS:
            keep = (ep["mode"] == mode) & (ep["method"] == method) & ~ep["failed"]
            row = (summary["mode"] == mode) & (summary["group"] == "all") & (summary["method"] == method)
            assert summary["score"][row][0] == pytest.approx(ep["score"][keep].mean(), abs=1e-12)
            assert summary["at_fault"][row][0] == pytest.approx(ep["at_fault_collision"][keep].mean(), abs=1e-12)


def test_simulate_with_the_defaults_is_hype_simulate_with_its_defaults(tmp_path):
    # As a user runs both: no argument but the CSV (the bundled scenes, 2 s of history, 5 to 15 s episodes,
    # log-replay, constant-velocity, idm-lane-following and hype, non-reactive traffic).
    exe = tool("HYPE_SIMULATE")
    out_csv = tmp_path / "episodes.csv"
    subprocess.run([exe, "--csv", out_csv, "--quiet"], check=True, stdout=subprocess.DEVNULL)
    out = hype.simulate(progress=False)
    assert_same_table(out_csv, out["episodes"], {})
    assert len(out["episodes"]["method"]) == 8 * 4


def test_simulate_refuses_what_hype_simulate_refuses():
    with pytest.raises(ValueError, match="unknown method"):
        hype.simulate(methods=["nope"], progress=False, **SIM_LENGTHS)
    with pytest.raises(ValueError, match="non-reactive"):
        hype.simulate(methods=["hype-oracle"], modes="reactive", progress=False, **SIM_LENGTHS)
    with pytest.raises(ValueError, match="mode"):
        hype.simulate(methods=["hype"], modes="sideways", progress=False, **SIM_LENGTHS)
    with pytest.raises(ValueError, match="shortest episode"):
        hype.simulate(methods=["hype"], progress=False, history_s=1.0, min_episode_s=4.0, max_episode_s=3.0)


def test_progress_is_reported_case_by_case_and_the_gil_is_released():
    seen = []
    hype.evaluate(methods=["hype"], max_cases=5, progress=lambda done, total, label: seen.append((done, total, label)))
    assert [d for d, _, _ in seen] == [0, 1, 2, 3, 4, 5] and all(t == 5 for _, t, _ in seen)
    assert seen[0][2] == "USA_Lanker-1_1_T-1" and seen[-1][2] == ""

    # While a run plans in another thread, this one keeps running Python: it spins at least a fifth as
    # fast as alone. (Were the GIL held while planning, it would run only in the interpreter's 5 ms
    # switches at the progress calls: a few percent of the time.)
    import time

    def spin(seconds):
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            n += 1
        return n

    alone = spin(0.2) / 0.2
    done = threading.Event()
    result = {}

    def work():
        result["out"] = hype.simulate(methods=["hype", "pdm-closed"], max_episodes=16, progress=False, **SIM_LENGTHS)
        done.set()

    t = threading.Thread(target=work)
    start = time.perf_counter()
    t.start()
    spins = 0
    while not done.is_set():
        spins += 1
        time.perf_counter()
    elapsed = time.perf_counter() - start
    t.join()
    assert len(result["out"]["episodes"]["method"]) == 32
    assert spins > 0.2 * alone * elapsed, f"{spins} loops in {elapsed:.2f} s, {alone:.0f}/s alone: is the GIL released?"


def test_progress_bar_with_tqdm(capsys):
    pytest.importorskip("tqdm")
    hype.evaluate(methods=["hype"], max_cases=3, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "cases" in err


def test_progress_line_without_tqdm(capsys, monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_tqdm(name, *args, **kwargs):
        if name == "tqdm":
            raise ImportError("no tqdm")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_tqdm)
    hype.evaluate(methods=["hype"], max_cases=3, progress=True)
    err = capsys.readouterr().err
    assert "3/3 cases" in err
    hype.evaluate(methods=["hype"], max_cases=3, progress=False)
    assert capsys.readouterr().err == ""
