"""The harder look of a tabletop scene: seeded, visible in the images, and never in the physics."""
from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from pickbench import config, seeding
from pickbench.sim import appearance, cobot_grasp

SETTINGS = appearance.LookSettings()


@pytest.fixture(scope="module")
def scene(paper_params):
    s = cobot_grasp.CobotScene(cobot_grasp.world_settings(config.load(["cobot_grasp"], paper_params).cobot_grasp))
    yield s
    s.close()


def _draw(index: int, settings=SETTINGS) -> appearance.Look:
    return appearance.draw(seeding.rng(0, "test", "look", index), settings, (0.45, 0.0), 0.32)


def _render(scene, light=None):
    base, yaw = scene.world.camera_base
    cam = scene.world.camera
    _, _, rgba, _, _ = p.getCameraImage(cam.size, cam.size, viewMatrix=cam.view(base, yaw).flatten(order="F").tolist(),
                                        projectionMatrix=cam.projection().flatten(order="F").tolist(),
                                        renderer=p.ER_TINY_RENDERER, physicsClientId=scene.client, **(light or {}))
    return np.asarray(rgba, np.uint8).reshape(cam.size, cam.size, 4)[..., :3].astype(int)


def test_a_look_is_a_function_of_its_seed_and_turning_one_nuisance_off_keeps_the_others():
    first, again, other = _draw(1), _draw(1), _draw(2)
    assert np.array_equal(first.texture, again.texture) and first.light == again.light
    assert first.patches == again.patches
    assert not np.array_equal(first.texture, other.texture)
    plain = _draw(1, appearance.LookSettings(texture=False, lighting=False))
    assert plain.texture is None and plain.light == {} and plain.patches == first.patches
    textures = [_draw(i).texture for i in range(30)]
    assert all(t.shape == (appearance.TEXTURE_SIZE, appearance.TEXTURE_SIZE, 3) and t.dtype == np.uint8
               for t in textures)
    assert min(t.std() for t in textures) > 5  # every pattern has two colours to show


def test_texture_patches_and_light_change_the_image_and_not_the_physics(scene):
    state = scene.reset(seeding.rng(0, "test", "look-scene"), ("duck", "cube"))
    plain = _render(scene)
    look = _draw(3)
    patches = appearance.apply(scene.client, scene.table, look, cobot_grasp.TABLE_TOP)
    textured = _render(scene)
    assert len(patches) == len(look.patches)
    assert np.abs(textured - plain).mean() > 5  # the table top fills much of the view
    for body in patches:  # visual only: nothing can touch them
        assert p.getCollisionShapeData(body, -1, physicsClientId=scene.client) == ()
    scene.arm.hold(0.5)
    assert np.allclose(scene.state()["centres"], state["centres"], atol=1e-3)  # the objects did not move
    lit = _render(scene, look.light)
    assert np.abs(lit - textured).mean() > 2


def test_depth_noise_has_the_stated_spread_and_holes():
    depth = np.full((224, 224), 0.7, np.float32)
    noisy = appearance.noisy_depth(depth, seeding.rng(0, "test", "depth"), SETTINGS, far=1.0)
    holes = noisy == 1.0
    assert holes.mean() == pytest.approx(SETTINGS.depth_dropout, abs=0.005)
    assert (noisy[~holes] - 0.7).std() == pytest.approx(SETTINGS.depth_noise, rel=0.05)
    assert np.array_equal(noisy, appearance.noisy_depth(depth, seeding.rng(0, "test", "depth"), SETTINGS, far=1.0))


def test_the_hard_variant_keeps_the_plain_scene_s_objects_and_changes_only_what_the_camera_sees(paper_params):
    params = config.load(["cobot_grasp", "cobot_grasp_hard"], paper_params)
    scenes = {task: cobot_grasp.CobotScene(cobot_grasp.task_world(params, task))
              for task in ("cobot_grasp", "cobot_grasp_hard")}
    try:
        seen = {}
        for task, s in scenes.items():
            state = s.reset(seeding.rng(0, "demos", "cobot_grasp", 5), s.world.seen)
            seen[task] = state, s.observe(), s.grasp(*state["centres"][0][:2], 0.0).reason
        again = scenes["cobot_grasp_hard"]
        state = again.reset(seeding.rng(0, "demos", "cobot_grasp", 5), again.world.seen)
        repeat = again.observe()
    finally:
        for s in scenes.values():
            s.close()
    (plain, (rgb, depth), plain_grasp), (hard, (hard_rgb, hard_depth), hard_grasp) = seen.values()
    assert plain["names"] == hard["names"] and np.array_equal(plain["centres"], hard["centres"])
    assert plain_grasp == hard_grasp  # the look is not in the physics
    assert np.abs(hard_rgb.astype(int) - rgb).mean() > 5 and not np.array_equal(hard_depth, depth)
    assert np.array_equal(repeat[0], hard_rgb) and np.array_equal(repeat[1], hard_depth)  # a function of the seed
    assert (hard_depth == 255).mean() >= 0.5 * SETTINGS.depth_dropout  # the lost pixels read as far
