"""pytest configuration of tools/train: where the C++ tools and the data are (set by ctest python.train;
tests that need what is missing skip)."""
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


def _path(var: str, default: str | None = None) -> str | None:
    p = os.environ.get(var, default)
    return p if p and os.path.exists(p) else None


def _tool(var: str) -> str:
    p = _path(var)
    if not p:
        pytest.skip(f"{var} (the path of the built tool) is not set")
    return p


@pytest.fixture(scope="session")
def hype_export() -> str:
    return _tool("HYPE_EXPORT")


@pytest.fixture(scope="session")
def hype_predict() -> str:
    return _tool("HYPE_PREDICT")


@pytest.fixture(scope="session")
def bundled_scenes() -> str:
    return os.path.join(REPO, "tests", "data", "commonroad")


@pytest.fixture(scope="session")
def ngsim() -> str:
    p = _path("HYPE_SHARED", os.path.join(os.path.dirname(REPO), "shared"))
    d = os.path.join(p, "data", "commonroad-ngsim") if p else None
    if not d or not os.path.isdir(d):
        pytest.skip("the shared NGSIM set is not here")
    return d
