"""camera.renderer: TinyRenderer or pybullet's EGL plugin, each physics client drawn by the renderer its camera
names, the same pictures whatever the number of workers, and a plain error on a machine without EGL."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pickbench.core import config, store
from pickbench.core.errors import ParamsError
from pickbench.core.pool import WORKERS_ENV
from pickbench.sim import render
from pickbench.sim.camera import Pinhole
from pickbench.sim.world import connect, disconnect
from pickbench.tasks.cobot_grasp import world as cobot_grasp
from pickbench.tasks.guide_pick import demos
from pickbench.tasks.guide_pick.world import GuidePickScene


def _egl(world):
    return dataclasses.replace(world, camera=dataclasses.replace(world.camera, renderer="egl"))


def _egl_here() -> bool:
    """Whether the EGL plugin loads on this machine; where it does not, the tests check its error instead."""
    try:
        render.egl_implementation()
    except ParamsError as error:
        assert "camera.renderer: tiny" in str(error)
        return False
    return True


def test_egl_guide_pick_demos_are_the_same_with_one_or_two_workers_and_not_tinyrenderers(paper_params, world,
                                                                                         tmp_path, monkeypatch):
    egl_world = _egl(world)
    if not _egl_here():
        with pytest.raises(ParamsError, match="EGL renderer plugin does not load on this machine"):
            GuidePickScene(egl_world)
        return
    settings = dataclasses.replace(config.load(["demos"], paper_params).demos.guide_pick, episodes=2,
                                   shard_size=100, extra_stop_views=1)
    outputs = {}
    for name, settings_world, workers in (("egl1", egl_world, 1), ("egl2", egl_world, 2), ("tiny", world, 1)):
        monkeypatch.setenv(WORKERS_ENV, str(workers))
        demos.record(settings_world, settings, seed=5, out_dir=tmp_path / name)
        outputs[name] = store.read_all(tmp_path / name)
    for key in outputs["egl1"]:
        np.testing.assert_array_equal(outputs["egl1"][key], outputs["egl2"][key], err_msg=key)
    # The same episodes (the expert reads the simulator, not the pictures), drawn otherwise.
    np.testing.assert_array_equal(outputs["egl1"]["motion"], outputs["tiny"]["motion"])
    difference = np.abs(outputs["egl1"]["images"].astype(int) - outputs["tiny"]["images"]).mean()
    assert 1 < difference < 100, difference


def test_an_egl_cobot_scene_keeps_every_arm_mesh_and_gives_tinyrenderers_depth(paper_params):
    """The EGL plugin's light casts shadows, so a link out of view can still darken the picture: its scenes load
    every visual mesh. Depth is geometry: the two renderers agree on it to within a millimetre or so."""
    params = config.load(["cobot_grasp"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp)
    egl_world = _egl(world)
    if not _egl_here():
        with pytest.raises(ParamsError, match="EGL renderer plugin does not load on this machine"):
            cobot_grasp.CobotScene(egl_world)
        return
    pictures = {}
    for name, settings in (("tiny", world), ("egl", egl_world), ("egl again", egl_world)):
        scene = cobot_grasp.CobotScene(settings)
        try:
            scene.reset(np.random.default_rng(3), settings.seen)
            pictures[name] = scene.observe()
            assert (scene.arm_visuals is True) == (settings.camera.renderer == "egl")
        finally:
            scene.close()
    for a, b in zip(pictures["egl"], pictures["egl again"]):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(pictures["egl"][0], pictures["tiny"][0])
    depth_levels = np.abs(pictures["egl"][1].astype(int) - pictures["tiny"][1])
    assert np.mean(depth_levels <= 1) > 0.99  # 8 bits over 0.6 m: one level is 2.4 mm


def test_a_machine_where_egl_does_not_load_gets_a_plain_error_with_what_to_do(monkeypatch):
    """Without an EGL vendor library (glvnd reads this variable), the plugin ends the process that loads it:
    the probe's child process takes that, and the stage gets a ParamsError instead."""
    monkeypatch.setenv("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent/egl_vendor.json")
    with pytest.raises(ParamsError) as error:
        render.egl_implementation.__wrapped__()
    for words in ("does not load on this machine", "libegl1 libegl-mesa0", "camera.renderer: tiny"):
        assert words in str(error.value)


def test_a_camera_in_a_client_of_the_other_renderer_is_refused_rather_than_drawn_otherwise():
    """In a client with the plugin every picture is the plugin's, and without it pybullet quietly draws a
    hardware request with TinyRenderer: either would give a camera another renderer's pixels."""
    camera = Pinhole((0.0, 0.0, 1.0), 45.0, 60.0, 32, renderer="egl")
    client = connect()
    try:
        with pytest.raises(RuntimeError, match="renders with 'tiny'"):
            camera.render(client, (0.0, 0.0, 0.0), 0.0)
    finally:
        disconnect(client)
    with pytest.raises(ParamsError, match="valid: tiny, egl"):
        render.load(client, "opengl")
