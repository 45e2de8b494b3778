"""Fixtures of the Python tests: the bundled scene, a case of it and the C++ reference tool.

ctest runs these with PYTHONPATH=<build>/python and sets HYPE_PLAN_DUMP, HYPE_DATA_DIR and
HYPE_SOURCE_DIR (python/CMakeLists.txt); run by hand the same way (docs/python.md).
"""

import os
import pathlib

import pytest

import hype

SOURCE_DIR = pathlib.Path(os.environ.get("HYPE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
DATA_DIR = pathlib.Path(os.environ.get("HYPE_DATA_DIR", SOURCE_DIR / "tests" / "data"))
SCENE_FILE = DATA_DIR / "commonroad" / "USA_Lanker-1_1_T-1.xml"


@pytest.fixture(scope="session")
def scene():
    return hype.read_commonroad(SCENE_FILE)


@pytest.fixture(scope="session")
def case(scene):
    ego = scene.choose_ego()
    return scene.make_case(ego, scene.planning_steps(ego)[0])


@pytest.fixture(scope="session")
def route(case):
    return case.logged_route()


@pytest.fixture(scope="session")
def plan_dump():
    exe = os.environ.get("HYPE_PLAN_DUMP")
    if not exe or not os.path.exists(exe):
        pytest.skip("HYPE_PLAN_DUMP (the C++ hype_plan_dump) is not set; run through ctest")
    return exe
