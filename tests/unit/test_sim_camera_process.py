"""The sim camera's own process renders exactly what the in-thread renderer renders."""

from __future__ import annotations

import numpy as np
import pytest

from console.sim.camera_process import CameraProcess
from console.sim.render import Renderer
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld, render_frame


def test_the_camera_process_renders_the_same_frame_as_the_thread(robot_model):
    world = DressingWorld(robot_model, SceneCondition(), seed=0)
    frame = world.frame()
    local = render_frame(robot_model, frame, Renderer(64, 48))
    proc = CameraProcess(robot_model.urdf_path, 64, 48)
    try:
        rgb, ids, depth = proc.render(frame)
        assert np.array_equal(rgb, local.rgb) and np.array_equal(ids, local.object_ids)
        assert np.array_equal(depth, local.depth_m)
        world.step(world.last.q)
        assert proc.render(world.frame())[0].shape == (48, 64, 3)  # it keeps serving
    finally:
        proc.close()
    assert not proc.alive


def test_a_child_that_dies_while_starting_is_a_failed_start(tmp_path):
    # The sim then renders in its own thread; an EOFError here would kill its camera thread instead.
    with pytest.raises(RuntimeError, match="did not start"):
        CameraProcess(tmp_path / "missing.urdf", 64, 48)
