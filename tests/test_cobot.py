"""cobot_grasp in parts: the world and its grasp, eq. 3, the object sets, and Q-learning on a known map."""
from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import yaml

from pickbench.core import config, seeding
from pickbench.core.errors import ParamsError
from pickbench.tasks.cobot_grasp import appearance
from pickbench.tasks.cobot_grasp import policy as cobot_policy
from pickbench.tasks.cobot_grasp import train as qlearning
from pickbench.tasks.cobot_grasp import world as cobot_grasp
from pickbench.tasks.cobot_grasp.demos import TASK
from pickbench.tasks.cobot_grasp.evaluate import scene_jobs
from pickbench.tasks.cobot_grasp.heads import QMapHead


@pytest.fixture(scope="module")
def world(paper_params):
    params = config.load(["cobot_grasp", "cobot_grasp_physics"], paper_params)
    return cobot_grasp.world_settings(params.cobot_grasp, physics=params.cobot_grasp_physics)


@pytest.fixture(scope="module")
def scene(world):
    s = cobot_grasp.CobotScene(world)
    yield s
    s.close()


def _duck_scene(scene, seed):
    for index in range(seed, seed + 50):
        state = scene.reset(np.random.default_rng(index), ("duck",))
        if len(state["names"]) == 1:
            return state
    raise AssertionError("no one-duck scene drawn")


def test_a_grasp_at_the_true_position_lifts_the_duck_and_one_beside_it_closes_on_nothing(scene):
    state = _duck_scene(scene, 0)
    x, y, _ = state["centres"][0]
    assert scene.grasp(x, y, 0.0).reason == "success"
    state = _duck_scene(scene, 0)
    x, y, _ = state["centres"][0]
    assert scene.grasp(x, y + 0.09, 0.0).reason == "closed_on_nothing"


def test_a_fixed_wrist_along_the_screwdriver_fails_and_turned_across_it_lifts_it(scene):
    for index in range(100):
        state = scene.reset(np.random.default_rng(index), ("screwdriver",))
        if len(state["names"]) == 1:
            break
    else:
        raise AssertionError("no scene of the first 100 holds the screwdriver alone")
    x, y, _ = state["centres"][0]
    across = cobot_grasp.oracle_yaw(state["narrow_yaws"][0], math.pi)
    assert scene.grasp(x, y, across + math.pi / 2).reason != "success"  # fingers closing along its length
    scene.reset(np.random.default_rng(index), ("screwdriver",))
    assert scene.grasp(x, y, across).reason == "success"


@pytest.mark.parametrize("tunnels, reason", [(False, "off_table"), (True, "through_floor")])
def test_an_object_off_the_table_or_under_the_floor_ends_the_grasp_with_that_fault(scene, tunnels, reason):
    import pybullet as p

    state = _duck_scene(scene, 0)
    x, y, _ = state["centres"][0]
    body = scene.bodies[0]
    p.resetBasePositionAndOrientation(body, (1.6, 0.0, 0.05), (0, 0, 0, 1), physicsClientId=scene.client)  # on the floor
    if tunnels:  # made to happen: no contact between the duck and the floor plane (body 0, loaded first)
        assert p.getBodyInfo(0, physicsClientId=scene.client)[1] == b"plane"
        p.setCollisionFilterPair(0, body, -1, -1, 0, physicsClientId=scene.client)
    assert scene.grasp(x, y, 0.0).reason == reason  # the fingers close on nothing where the duck was


def test_the_same_seed_rebuilds_the_same_scene_and_images(scene):
    a = scene.reset(np.random.default_rng(7), ("duck", "cube", "cylinder"))
    rgb_a, depth_a = scene.observe()
    scene.reset(np.random.default_rng(8), ("duck", "cube", "cylinder"))
    b = scene.reset(np.random.default_rng(7), ("duck", "cube", "cylinder"))
    rgb_b, depth_b = scene.observe()
    assert np.array_equal(a["centres"], b["centres"]) and a["names"] == b["names"]
    assert np.array_equal(rgb_a, rgb_b) and np.array_equal(depth_a, depth_b)
    assert depth_a.dtype == np.uint8 and 0 < depth_a.mean() < 255


def test_a_scene_rebuilt_without_visuals_grasps_bit_for_bit_as_with_them_and_cannot_be_observed(scene):
    """The evaluate stage grasps in scenes rebuilt with visuals=False (the arm's visual meshes are most of its
    load): the physics must not notice."""
    outcomes = []
    for visuals in (True, False, True):
        state = scene.reset(np.random.default_rng(11), ("duck", "cube", "screwdriver"), visuals=visuals)
        x, y, _ = state["centres"][0]
        yaw = cobot_grasp.oracle_yaw(state["narrow_yaws"][0], state["symmetries"][0])
        outcome = scene.grasp(x, y, yaw)
        outcomes.append((state["centres"].tobytes(), outcome.reason, outcome.rise))
    assert outcomes[0] == outcomes[1] == outcomes[2] and outcomes[0][2] > 0
    scene.reset(np.random.default_rng(11), ("duck",), visuals=False)
    with pytest.raises(RuntimeError, match="without the arm's visual shapes"):
        scene.observe()


def _links_with_visual_meshes(scene) -> set[int]:
    """The arm's links drawn with their visual meshes; the others are drawn as their collision shapes."""
    import pybullet as p

    shapes = p.getVisualShapeData(scene.arm.id, physicsClientId=scene.client)
    return {shape[1] for shape in shapes if b"/collision/" not in shape[4] and not shape[4].endswith(b"_hull.stl")}


def test_a_scene_renders_with_the_visual_meshes_of_the_links_in_view_only_to_the_same_bits(world, scene):
    """At the home pose the camera sees the arm's base alone, so a scene to observe loads the other links
    without their visual meshes (drawn as their collision shapes, out of view): the same pictures as with
    every mesh. A camera that sees more of the arm keeps more; a look that lights the scene keeps them all
    (an out-of-view link's shadow falls into view)."""
    full = cobot_grasp.CobotScene(world)
    full.arm_visuals = True  # as if every link could show
    try:
        assert scene.arm_visuals == frozenset({"link_base"})
        for index in range(3):
            for s in (scene, full):
                s.reset(np.random.default_rng(100 + index), world.seen)
            assert _links_with_visual_meshes(scene) == {0} and _links_with_visual_meshes(full) == set(range(14))
            for lean_image, full_image in zip(scene.observe(), full.observe()):
                assert np.array_equal(lean_image, full_image), index
    finally:
        full.close()
    wide = replace(world, camera=replace(world.camera, fov_deg=80.0))
    assert {"link_base", "xarm_gripper_base_link", "left_finger"} <= cobot_grasp.rendered_arm_visuals(wide, scene.home)
    look = appearance.LookSettings()
    assert look.lighting and cobot_grasp.rendered_arm_visuals(replace(world, look=look), scene.home) is True
    unlit = replace(world, look=replace(look, lighting=False))
    assert cobot_grasp.rendered_arm_visuals(unlit, scene.home) == frozenset({"link_base"})


def test_a_grasp_runs_on_the_grasp_physics_params_and_the_next_scene_s_picture_does_not(world):
    """cobot_grasp_physics reaches the grasp (solver iterations and move times), and a scene settled after a
    grasp on other physics is the picture it is after a grasp on the committed ones, so a change of it leaves
    the demos' images, the features and the training as they are."""
    fewer_iterations = replace(world, physics=replace(world.physics, solver_iterations=25))
    faster = replace(world, physics=replace(world.physics, solver_iterations=25, lift=0.6, lifted_hold=0.5))
    outcomes, pictures = [], []
    for settings in (world, fewer_iterations, faster):
        scene = cobot_grasp.CobotScene(settings)
        try:
            state = _duck_scene(scene, 0)
            x, y, _ = state["centres"][0]
            outcomes.append(scene.grasp(x, y, 0.0))
            scene.reset(np.random.default_rng(7), ("duck", "cube", "cylinder"))
            pictures.append(scene.observe())
        finally:
            scene.close()
    assert all(o.success for o in outcomes) and len({o.rise for o in outcomes}) == 3
    for committed, *others in zip(*pictures):
        for other in others:
            np.testing.assert_array_equal(committed, other)
    untouched = cobot_grasp.CobotScene(replace(world, physics=None))  # the training stages' world
    try:
        state = _duck_scene(untouched, 0)
        with pytest.raises(RuntimeError, match="cobot_grasp_physics"):
            untouched.grasp(*state["centres"][0][:2], 0.0)
    finally:
        untouched.close()


def test_the_other_sets_scenes_do_not_move_when_the_seen_count_changes(world):
    few, few_sets = scene_jobs(world, SimpleNamespace(seen_episodes=3, unseen_episodes=4, wide_episodes=2), 0, (0,))
    many, many_sets = scene_jobs(world, SimpleNamespace(seen_episodes=5, unseen_episodes=4, wide_episodes=2), 0, (0,))
    assert few_sets == ["seen"] * 3 + ["unseen"] * 4 + ["wide"] * 2
    assert many_sets == ["seen"] * 5 + ["unseen"] * 4 + ["wide"] * 2
    assert few[3:] == many[5:] and few[:3] == many[:3]
    assert len({job[:3] for job in many}) == len(many)  # no two scenes share a seed
    assert {job[3] for job in many[9:]} == {world.wide}


def test_each_training_seed_has_scenes_of_its_own_and_adding_one_moves_none():
    world = SimpleNamespace(seen=("duck",), unseen=("bar",), wide=("random_000",))
    settings = SimpleNamespace(seen_episodes=2, unseen_episodes=1, wide_episodes=1)
    two, sets = scene_jobs(world, settings, 0, (0, 1))
    three, _ = scene_jobs(world, settings, 0, (0, 1, 2))
    assert sets == ["seen", "seen", "unseen", "wide"] * 2 and [job[4] for job in two] == [0] * 4 + [1] * 4
    assert three[:8] == two
    streams = {tuple(seeding.rng(seed, stage, TASK, index, run).integers(0, 2**62, 4))
               for seed, stage, index, _, run in three}
    assert len(streams) == len(three)


def test_reward_is_eq3_within_2_cm_and_zero_beyond():
    assert qlearning.eq3(0.0) == pytest.approx(1.0)
    assert qlearning.eq3(0.015) == pytest.approx(1 / 1.015)
    assert qlearning.eq3(0.0201) == 0.0 and qlearning.eq3(0.5) == 0.0
    xs = ys = np.arange(-0.05, 0.0501, 0.01)
    centres = np.array([[[0.0, 0.0, 0.7], [np.nan] * 3, [np.nan] * 3]])
    maps = qlearning.reward_maps(centres, np.array([[0.0, np.nan, np.nan]]), np.array([[math.pi, np.nan, np.nan]]),
                                 xs, ys, np.zeros(1), None)[0, 0]
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    d = np.hypot(gx, gy)
    assert np.all(maps[d > 0.0201] == 0) and np.all(maps[d <= 0.0199] > 0)
    # Two objects 3 cm apart: each cell earns eq. 3 of its nearest one (not their sum, not a flat reward).
    centres = np.array([[[0.0, 0.0, 0.7], [0.03, 0.0, 0.7], [np.nan] * 3]])
    maps = qlearning.reward_maps(centres, np.array([[0.0, 0.0, np.nan]]), np.array([[math.pi, math.pi, np.nan]]),
                                 xs, ys, np.zeros(1), None)[0, 0]
    np.testing.assert_allclose(maps, qlearning.eq3(np.minimum(d, np.hypot(gx - 0.03, gy))), rtol=1e-6)


def test_rotation_reward_needs_the_fingers_across_the_narrow_width():
    xs = ys = np.array([0.0])
    centres = np.array([[[0.0, 0.0, 0.7], [np.nan] * 3, [np.nan] * 3]])
    yaws = np.arange(4) * math.pi / 4
    # Narrowest width along world x: the fingers close along yaw + 90 degrees, so yaw 90 degrees fits.
    maps = qlearning.reward_maps(centres, np.array([[0.0, np.nan, np.nan]]), np.array([[math.pi, np.nan, np.nan]]),
                                 xs, ys, yaws, math.radians(25))[0, :, 0, 0]
    assert maps.tolist() == [0.0, 0.0, pytest.approx(1.0), 0.0]
    round_object = qlearning.reward_maps(centres, np.array([[0.0, np.nan, np.nan]]),
                                         np.array([[0.0, np.nan, np.nan]]), xs, ys, yaws, math.radians(25))
    assert np.all(round_object > 0)


def test_the_two_object_sets_never_share_an_object(paper_params, tmp_path):
    world = config.load(["cobot_grasp"], paper_params).cobot_grasp
    assert world.seen and world.unseen and not set(world.seen) & set(world.unseen)
    assert "duck" in world.seen and "screwdriver" in world.unseen
    data = yaml.safe_load(paper_params.read_text())
    data["cobot_grasp"]["unseen"] = ["screwdriver", "duck"]
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ParamsError, match="share duck"):
        config.load(["cobot_grasp"], bad)


def test_a_grid_too_coarse_for_the_reward_radius_is_refused(paper_params, tmp_path):
    data = yaml.safe_load(paper_params.read_text())
    data["cobot_grasp"]["grid_cells"] = 8
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ParamsError, match="at least 12 cells"):
        config.load(["cobot_grasp"], bad)


def test_cell_centres_project_inside_the_image(world):
    pixels = world.cell_pixels()
    assert pixels.shape == (world.grid_cells, world.grid_cells, 2)
    assert np.all((pixels > 0) & (pixels < world.camera.size))
    # Rows run away from the robot towards the camera: down the image; columns to +y: right in the image.
    assert pixels[-1, 0, 1] > pixels[0, 0, 1] and pixels[0, -1, 0] > pixels[0, 0, 0]


def _toy(n, rng, size=8):
    """Maps where channel 0 of the first image has a bump at the object's cell; the reward is that cell."""
    maps = rng.normal(0, 0.3, (n, 4, size, size)).astype(np.float32)
    rewards = np.zeros((n, 1, size, size), np.float32)
    for k in range(n):
        i, j = rng.integers(size, size=2)
        maps[k, 0, i, j] += 3.0
        rewards[k, 0, i, j] = 1.0
    return torch.from_numpy(maps), rewards


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("mapping", ["projection", "paper"])
def test_q_learning_learns_a_toy_map_where_the_answer_is_known(mapping, precision):
    rng = np.random.default_rng(0)
    size = 8
    centres = (np.arange(size) + 0.5) / size * 2 - 1
    gy, gx = np.meshgrid(centres, centres, indexing="ij")
    grid = torch.from_numpy(np.stack([gx, gy], -1)).float()  # cell (i, j) reads pixel (row i, column j)
    torch.manual_seed(0)
    head = QMapHead(2, mapping, grid[None], grid[None], width=16)
    maps, rewards = _toy(300, rng, size)
    val_maps, val_rewards = _toy(50, rng, size)
    s = SimpleNamespace(lr=3e-3, weight_decay=0.0, session1_episodes=50, session2_episodes=300, batch_size=10,
                        epsilon_start=0.9, epsilon_end=0.05, epsilon_decay=200, alpha=0.7, gamma=0.9,
                        positive_weight=10.0, accuracy_every=50, accuracy_attempts=50, precision=precision)
    before = qlearning._hits(head, val_maps, val_rewards).mean()
    curve1, _ = qlearning.run_session(head, 1, maps, rewards, val_maps, val_rewards, s, rng, "toy")
    curve2, timing = qlearning.run_session(head, 2, maps, rewards, val_maps, val_rewards, s, rng, "toy")
    after = qlearning._hits(head, val_maps, val_rewards).mean()
    assert before < 0.2 and after >= 0.9, (before, after)
    assert [r["session"] for r in curve1 + curve2] == [1] * 1 + [2] * 6
    assert timing["forward_seconds"] > 0 and np.isfinite(timing["final_loss"])


def test_the_chosen_grasp_is_the_centre_of_the_rewarded_disc_not_just_its_best_cell():
    """eq. 3 is nearly flat over its 2 cm disc, so the greedy cell may sit at the disc's edge; the executed
    grasp is the disc's centroid."""
    xs = ys = np.arange(32) * 0.01
    centre = np.array([[[0.153, 0.161, 0.7], [np.nan] * 3, [np.nan] * 3]])
    rewards = qlearning.reward_maps(centre, np.full((1, 3), np.nan), np.full((1, 3), np.nan), xs, ys, np.zeros(1), None)
    q = torch.from_numpy(rewards).clone()
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    edge = np.unravel_index(np.argmax(np.where(q[0, 0].numpy() > 0, np.hypot(gx - 0.153, gy - 0.161), -1)), gx.shape)
    q[0, 0][edge] += 0.05  # the best cell: on the disc's edge
    (x, y, yaw), = cobot_policy.choose(q, xs, ys, np.zeros(1))
    assert cobot_policy.greedy(q)[0].tolist() == [0, *edge]
    assert math.hypot(x - 0.153, y - 0.161) < 0.004 < math.hypot(xs[edge[0]] - 0.153, ys[edge[1]] - 0.161)
