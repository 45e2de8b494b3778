"""Planning problems and CommonRoad solution files from Python."""

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import hype

from conftest import SCENE_FILE

SHARED = os.environ.get("HYPE_SHARED_DIR", "")
SCHEMA = os.path.join(SHARED, "data", "commonroad-schemas", "CommonRoadSolution_schema.xsd")


@pytest.fixture(scope="module")
def problem_plan(scene):
    case = scene.problem_case(0, vehicle_type=2)
    cfg = hype.PlannerConfig()
    cfg.vehicle = hype.commonroad_bicycle(2)
    result = hype.Planner(cfg).plan(case, case.problem_route())
    return case, cfg, result


def test_a_problem_case_plans_from_the_problems_initial_state(scene, problem_plan):
    case, cfg, result = problem_plan
    p = scene.problems[0]
    assert case.problem == p.id and case.step == p.initial_step
    assert case.scene is not scene and len(case.scene.agents) == len(scene.agents) + 1  # a copy with the ego added
    np.testing.assert_allclose(case.history()[-1, :4], p.initial[0, :4], atol=1e-12)
    assert case.problem_route().length > 0
    v = cfg.vehicle
    assert v.rear_to_reference == pytest.approx(1.422717) and v.wheelbase == pytest.approx(1.156196 + 1.422717)
    assert v.max_steer_rate == 0.2
    assert hype.commonroad_bicycle(2, max_steer_rate=0.4).max_steer_rate == 0.4
    with pytest.raises(ValueError, match="max_steer_rate"):
        hype.commonroad_bicycle(2, max_steer_rate=0.5)
    with pytest.raises(ValueError, match="not a planning problem"):
        scene.make_case(scene.choose_ego(), 10).problem_route()
    with pytest.raises(ValueError, match="out of range"):
        scene.problem_case(5)


def test_the_solution_document(tmp_path, scene, problem_plan):
    case, cfg, result = problem_plan
    path = tmp_path / "solution.xml"
    hype.write_commonroad_solution(path, case, result, cfg.vehicle, computation_time=0.01, date="2026-12-17T10:00:00")
    root = ET.parse(path).getroot()
    assert root.tag == "CommonRoadSolution"
    assert re.fullmatch(r"KS2:SM1:USA_Lanker-1_1_T-1:(2018b|2020a)", root.get("benchmark_id"))
    assert root.get("benchmark_id").endswith(scene.format_version)
    assert root.get("date") == "2026-12-17T10:00:00" and float(root.get("computation_time")) == 0.01
    trajs = root.findall("ksTrajectory")
    assert len(trajs) == 1 and trajs[0].get("planningProblem") == str(case.problem)
    states = trajs[0].findall("ksState")
    assert len(states) == result.plan.shape[0]
    p = scene.problems[0]
    for k, s in enumerate(states):
        assert sorted(c.tag for c in s) == sorted(["x", "y", "orientation", "velocity", "steeringAngle", "time"])
        assert int(s.findtext("time")) == p.initial_step + k
    world = result.world_plan(case)
    for k in (0, 7, len(states) - 1):
        assert float(states[k].findtext("x")) == world[k, 1] and float(states[k].findtext("y")) == world[k, 2]
    s0 = states[0]
    assert abs(float(s0.findtext("x")) - p.initial[0, 0]) < 0.1 and abs(float(s0.findtext("y")) - p.initial[0, 1]) < 0.1
    assert abs(float(s0.findtext("orientation")) - p.initial[0, 2]) < 0.1
    # The string and the file are the same document; an array plan gives the same document as the result.
    xml = hype.commonroad_solution_xml(case, result, cfg.vehicle, computation_time=0.01, date="2026-12-17T10:00:00")
    assert xml == path.read_text()
    assert hype.commonroad_solution_xml(case, result.plan, cfg.vehicle) == hype.commonroad_solution_xml(case, result, cfg.vehicle)


def test_bad_solution_requests_are_refused(tmp_path, scene, problem_plan):
    case, cfg, result = problem_plan
    with pytest.raises(ValueError, match="commonroad_bicycle"):
        hype.commonroad_solution_xml(case, result, hype.VehicleConfig())  # hype's rear-axle bicycle
    with pytest.raises(ValueError, match="cost"):
        hype.commonroad_solution_xml(case, result, cfg.vehicle, cost_function="XY1")
    with pytest.raises(ValueError, match="vehicle type 4"):
        hype.commonroad_solution_xml(case, result, cfg.vehicle, vehicle_type=4)
    with pytest.raises(ValueError, match="date"):
        hype.commonroad_solution_xml(case, result, cfg.vehicle, date="yesterday")
    with pytest.raises(ValueError, match="not a planning problem"):
        hype.commonroad_solution_xml(scene.make_case(scene.choose_ego(), 10), result, cfg.vehicle)
    bad = result.plan.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        hype.commonroad_solution_xml(case, bad, cfg.vehicle)
    with pytest.raises(ValueError, match="nowhere"):
        hype.write_commonroad_solution(tmp_path / "nowhere" / "s.xml", case, result, cfg.vehicle)


def test_the_python_twin_writes_the_cpp_demos_document(tmp_path, scene, problem_plan):
    demo = os.environ.get("HYPE_DEMO")
    if not demo:
        pytest.skip("HYPE_DEMO (the C++ hype_demo) is not set; run through ctest")
    out = tmp_path / "cpp.xml"
    subprocess.run([demo, "--solution", str(out), str(SCENE_FILE)], check=True, capture_output=True, cwd=tmp_path)
    cpp = ET.parse(out).getroot()
    case, cfg, result = problem_plan
    py = ET.fromstring(hype.commonroad_solution_xml(case, result, cfg.vehicle))
    assert cpp.get("benchmark_id") == py.get("benchmark_id")
    assert [[c.text for c in s] for s in cpp.iter("ksState")] == [[c.text for c in s] for s in py.iter("ksState")]


def test_the_written_file_is_valid_against_the_official_schema(tmp_path, problem_plan):
    if not os.path.exists(SCHEMA) or not shutil.which("xmllint"):
        pytest.skip("the CommonRoad schema (../shared) or xmllint (Debian libxml2-utils) is missing")
    case, cfg, result = problem_plan
    path = tmp_path / "solution.xml"
    hype.write_commonroad_solution(path, case, result, cfg.vehicle, computation_time=0.5, date="2026-12-17T10:00:00",
                                   processor_name="test")
    r = subprocess.run(["xmllint", "--noout", "--schema", SCHEMA, str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    broken = path.read_text().replace("<velocity>", "<speed>").replace("</velocity>", "</speed>")
    path.write_text(broken)
    assert subprocess.run(["xmllint", "--noout", "--schema", SCHEMA, str(path)], capture_output=True).returncode != 0
