"""The Python package hype, built by setuptools driving the project's CMake (docs/python.md).

setuptools runs CMake to build the extension hype._hype (the target hype_python of python/CMakeLists.txt)
and packs it with python/hype (the package's Python part, the stubs and py.typed), the shipped weights
(models/ngsim-realtime, with its model card) and the bundled scenes (tests/data/commonroad).

Environment:
  HYPE_CMAKE_BUILD_DIR    a configured CMake build folder of this source tree whose hype_python is
                          built there (cmake --build DIR --target hype_python) instead of configuring one
  HYPE_PYTHON_BUILD_DIR   setuptools' own build folder (default build-python/ in the source tree)
  CMAKE_BUILD_PARALLEL_LEVEL  compile jobs (default: the CPU count)
"""

import os
import pathlib
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

ROOT = pathlib.Path(__file__).resolve().parent
BUILD = pathlib.Path(os.environ.get("HYPE_PYTHON_BUILD_DIR", ROOT / "build-python")).resolve()


def cmake_version():
    """The version of CMakeLists.txt's project(hype VERSION x.y.z)."""
    m = re.search(r"project\(\s*hype\s+VERSION\s+([0-9]+(?:\.[0-9]+)*)", (ROOT / "CMakeLists.txt").read_text())
    if not m:
        raise RuntimeError("setup.py: no project(hype VERSION ...) in CMakeLists.txt")
    return m.group(1)


class cmake_build_ext(build_ext):
    """Builds the extension with CMake and copies it where setuptools packs it."""

    def build_extension(self, ext):
        target = pathlib.Path(self.get_ext_fullpath(ext.name)).resolve()
        given = os.environ.get("HYPE_CMAKE_BUILD_DIR")
        if given:
            build_dir = pathlib.Path(given).resolve()
            if not (build_dir / "CMakeCache.txt").is_file():
                raise RuntimeError(f"setup.py: HYPE_CMAKE_BUILD_DIR={given} is not a configured CMake build folder")
        else:
            build_dir = BUILD / "cmake"
            subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                            "-DHYPE_BUILD_TESTS=OFF", "-DHYPE_BUILD_EXAMPLES=OFF", "-DHYPE_BUILD_BENCHMARKS=OFF",
                            "-DHYPE_BUILD_TOOLS=OFF", "-DHYPE_INSTALL=OFF", "-DHYPE_PYTHON=ON",
                            f"-DPython_EXECUTABLE={sys.executable}"], check=True)
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL", str(os.cpu_count() or 1))
        subprocess.run(["cmake", "--build", str(build_dir), "--target", "hype_python", "-j", jobs], check=True)
        built = sorted((build_dir / "python" / "hype").glob("_hype*.so"))
        if len(built) != 1:
            raise RuntimeError(f"setup.py: expected one extension _hype*.so in {build_dir / 'python' / 'hype'}, found {len(built)} "
                               "(is pybind11-dev installed, and pugixml? CMake's output above says what is missing)")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[0], target)


class data_build_py(build_py):
    """The package's Python part, plus the shipped weights and the bundled scenes inside it."""

    def run(self):
        super().run()
        package = pathlib.Path(self.build_lib) / "hype"
        for src, dst, pattern in ((ROOT / "models" / "ngsim-realtime", package / "models" / "ngsim-realtime", "*"),
                                  (ROOT / "tests" / "data" / "commonroad", package / "data" / "commonroad", "*")):
            dst.mkdir(parents=True, exist_ok=True)
            for f in sorted(src.glob(pattern)):
                if f.is_file():
                    shutil.copy2(f, dst / f.name)


BUILD.mkdir(parents=True, exist_ok=True)
setup(
    version=cmake_version(),
    packages=["hype"],
    package_dir={"hype": "python/hype"},
    package_data={"hype": ["__init__.pyi", "py.typed"]},
    ext_modules=[Extension("hype._hype", sources=[])],
    cmdclass={"build_ext": cmake_build_ext, "build_py": data_build_py},
    options={"build": {"build_base": str(BUILD)}, "egg_info": {"egg_base": str(BUILD)}},
    zip_safe=False,
)
