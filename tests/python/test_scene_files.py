"""hype.read_scene reads a file as the tools do (resampled to 0.1 s), and agents carry the file's type."""

import re

import numpy as np
import pytest

import hype

from conftest import SCENE_FILE


def at_step(path, tmp_path, dt):
    """The bundled scene's file with its timeStepSize set to `dt` (the same states, now dt apart)."""
    text = re.sub(r'timeStepSize="0\.1"', f'timeStepSize="{dt}"', SCENE_FILE.read_text(), count=1)
    out = tmp_path / path
    out.write_text(text)
    return out


def test_a_file_at_the_planners_step_reads_as_read_commonroad():
    a, b = hype.read_scene(SCENE_FILE), hype.read_commonroad(SCENE_FILE)
    assert a.dt == b.dt == pytest.approx(0.1) and a.steps == b.steps and len(a.agents) == len(b.agents)
    for x, y in zip(a.agents, b.agents):
        assert x.id == y.id and np.array_equal(x.track, y.track, equal_nan=True)


def test_a_coarser_file_is_resampled_to_the_planners_step(tmp_path):
    original = hype.read_commonroad(SCENE_FILE)
    coarse = hype.read_commonroad(at_step("USA_Lanker-1_1_T-1.xml", tmp_path, 0.2))
    scene = hype.read_scene(tmp_path / "USA_Lanker-1_1_T-1.xml")
    assert coarse.dt == pytest.approx(0.2) and scene.dt == pytest.approx(0.1)
    a0, a = original.agents[0], scene.agents[0]
    n = a0.track.shape[0]
    assert a.track.shape[0] == 2 * n - 1  # every 0.2 s sample, and one between each two
    # The samples are copied exactly; between two, positions are interpolated halfway.
    assert np.array_equal(a.track[::2, :2], a0.track[:, :2])
    assert np.allclose(a.track[1::2, :2], 0.5 * (a0.track[:-1, :2] + a0.track[1:, :2]))
    assert hype.read_scene(tmp_path / "USA_Lanker-1_1_T-1.xml", dt=0.2).dt == pytest.approx(0.2)
    with pytest.raises(ValueError):
        hype.read_scene(SCENE_FILE, dt=5.0)


def test_a_file_with_nothing_to_plan_on_is_refused_naming_it(tmp_path):
    text = re.sub(r"<lanelet .*?</lanelet>", "", SCENE_FILE.read_text(), flags=re.S)
    bare = tmp_path / "USA_Bare-1_1_T-1.xml"
    bare.write_text(text)
    with pytest.raises(hype.ParseError, match="USA_Bare-1_1_T-1.xml: no lanelets"):
        hype.read_scene(bare)


def test_agents_carry_the_files_type_and_role():
    scene = hype.read_scene(SCENE_FILE)
    assert {a.type for a in scene.agents} == {"car"}  # NGSIM: every obstacle a dynamic car
    assert not any(a.is_static for a in scene.agents)
    assert all(a.can_be_ego for a in scene.agents)
