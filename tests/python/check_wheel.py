#!/usr/bin/python3
"""The package as a user gets it: build the wheel, install it into a fresh venv, use it from elsewhere.

    check_wheel.py SOURCE_DIR CMAKE_BUILD_DIR SCRATCH_DIR

1. `python3 -m build --wheel --no-isolation` in SOURCE_DIR (setup.py drives CMake; the extension
   hype_python of CMAKE_BUILD_DIR is built there, HYPE_CMAKE_BUILD_DIR, so the test does not compile
   it a second time; .ci/run installs from a clean tree with no build folder);
2. the wheel holds the extension, the stubs, py.typed, the shipped weights and the bundled scenes;
3. `python3 -m venv --system-site-packages` (numpy from Debian) and `pip install --no-index` the wheel;
4. in a folder outside the source tree, with no PYTHONPATH: `import hype` comes from the venv,
   Planner.from_preset("learned") plans with the packaged weights, hype.evaluate runs one case, and
   copies of examples/python/plan_scene.py and my_model.py run.

The sanitizer runtimes of an instrumented build (LD_PRELOAD, as python.pytest has them) are kept for the
interpreters that import hype and left out of the build and pip steps. Exit code 0: all passed.
"""

import os
import pathlib
import shutil
import subprocess
import sys
import zipfile


def run(cmd, env, cwd):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], env=env, cwd=cwd, check=True)


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    source, cmake_build, scratch = (pathlib.Path(a).resolve() for a in sys.argv[1:])
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    plain = dict(base, HYPE_CMAKE_BUILD_DIR=str(cmake_build), HYPE_PYTHON_BUILD_DIR=str(scratch / "setuptools"))
    using = dict(base)  # the interpreters that import hype: with the sanitizer runtimes when given
    if "LD_PRELOAD" in os.environ:
        using["LD_PRELOAD"] = os.environ["LD_PRELOAD"]

    run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", scratch / "dist", source], plain, scratch)
    wheels = sorted((scratch / "dist").glob("hype-*.whl"))
    assert len(wheels) == 1, f"expected one wheel, found {wheels}"
    names = set(zipfile.ZipFile(wheels[0]).namelist())
    for want in ("hype/__init__.py", "hype/__init__.pyi", "hype/py.typed", "hype/models/ngsim-realtime/README.md",
                 "hype/models/ngsim-realtime/proposal-realtime.safetensors", "hype/models/ngsim-realtime/unet-realtime.safetensors",
                 "hype/data/commonroad/USA_Lanker-1_1_T-1.xml", "hype/data/commonroad/LICENSE.txt"):
        assert want in names, f"{wheels[0].name} has no {want}"
    assert any(n.startswith("hype/_hype") and n.endswith(".so") for n in names), f"{wheels[0].name} has no extension"
    print(f"{wheels[0].name}: {len(names)} files", flush=True)

    venv = scratch / "venv"
    run([sys.executable, "-m", "venv", "--system-site-packages", venv], plain, scratch)
    py = venv / "bin" / "python3"
    run([py, "-m", "pip", "install", "--no-index", "--no-deps", "--disable-pip-version-check", "--quiet", wheels[0]], plain, scratch)

    work = scratch / "elsewhere"
    work.mkdir()
    for example in ("plan_scene.py", "my_model.py"):
        shutil.copy2(source / "examples" / "python" / example, work / example)
    check = (
        "import pathlib, sys, hype\n"
        "here = pathlib.Path(hype.__file__).resolve()\n"
        f"assert here.is_relative_to(pathlib.Path({str(venv)!r}).resolve()), here\n"
        "assert pathlib.Path(hype.default_models_dir).is_relative_to(here.parent), hype.default_models_dir\n"
        "assert pathlib.Path(hype.bundled_scenes_dir).is_relative_to(here.parent), hype.bundled_scenes_dir\n"
        "scene = hype.read_commonroad(pathlib.Path(hype.bundled_scenes_dir) / 'USA_Lanker-1_1_T-1.xml')\n"
        "ego = scene.choose_ego()\n"
        "case = scene.make_case(ego, scene.planning_steps(ego)[0])\n"
        "r = hype.Planner.from_preset('learned').plan(case, case.logged_route())\n"
        "assert r.plan.shape[1] == 7 and len(r.candidates) > 0\n"
        "out = hype.evaluate(methods=['hype'], max_cases=1, progress=False)\n"
        "assert list(out['cases']['method']) == ['log-replay', 'hype'], out['cases']['method']\n"
        "print('installed hype', hype.__file__, 'plans with the packaged weights')\n"
    )
    run([py, "-c", check], using, work)
    run([py, "plan_scene.py", "--out", work / "plan.svg"], using, work)
    assert (work / "plan.svg").stat().st_size > 0
    run([py, "my_model.py"], using, work)
    print("check_wheel: passed")


if __name__ == "__main__":
    main()
