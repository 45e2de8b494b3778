"""The Python examples run as a new user runs them, and `import hype` works from a fresh process."""

import os
import subprocess
import sys

import hype

from conftest import SOURCE_DIR

EXAMPLES = SOURCE_DIR / "examples" / "python"


def run(args, cwd):
    """`args` in a fresh interpreter that has only PYTHONPATH and PATH (and, in a sanitized build, the
    sanitizer runtimes the extension needs preloaded: python/CMakeLists.txt)."""
    env = {"PYTHONPATH": os.environ["PYTHONPATH"], "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    for k in ("LD_PRELOAD", "ASAN_OPTIONS", "UBSAN_OPTIONS"):
        if k in os.environ:
            env[k] = os.environ[k]
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_import_from_a_fresh_process_with_only_pythonpath(tmp_path):
    r = run(["-c", "import hype; print(hype.Planner.__name__, hype.__file__)"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("Planner ") and os.path.dirname(hype.__file__) in r.stdout


def test_plan_scene_plans_the_bundled_scene_and_saves_a_picture(tmp_path):
    r = run([str(EXAMPLES / "plan_scene.py"), "--out", "plan.svg"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "USA_Lanker-1_1_T-1: ego " in out and "against the logged future: collision no" in out
    assert sum(line.startswith(" * ") for line in out.splitlines()) == 1  # one candidate is the plan
    svg = (tmp_path / "plan.svg").read_text()
    assert svg.startswith("<svg") and 'stroke="#d62728"' in svg and svg.rstrip().endswith("</svg>")


def test_plan_scene_takes_a_file_and_reports_a_bad_one(tmp_path):
    scene = SOURCE_DIR / "tests" / "data" / "commonroad" / "USA_Peach-4_8_T-1.xml"
    r = run([str(EXAMPLES / "plan_scene.py"), str(scene), "--out", "x.svg"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "USA_Peach-4_8_T-1" in r.stdout and (tmp_path / "x.svg").exists()
    bad = tmp_path / "bad.xml"
    bad.write_text("not xml")
    r = run([str(EXAMPLES / "plan_scene.py"), str(bad)], tmp_path)
    assert r.returncode != 0 and "ParseError" in r.stderr and "bad.xml" in r.stderr


def test_my_model_plugs_a_python_occupancy_model_in(tmp_path):
    r = run([str(EXAMPLES / "my_model.py")], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "the Python model was called 6 times" in r.stdout  # K = 3 proposals, two cycles
    assert "python discs" in r.stdout and "hype constant velocity" in r.stdout
