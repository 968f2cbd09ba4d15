"""The guide_pick world: the experts pick, and failures are named for what happened."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from pickbench.core import seeding
from pickbench.sim import experts, xarm


def _drive_expert(scene, rng, limit=30):
    for _ in range(limit):
        motion = scene.expert_motion()
        if motion == "stop":
            return True
        scene.drive(motion, rng)
    return False


def test_expert_drives_to_the_object_and_picks_it(scene):
    picked = 0
    for index, distance in enumerate((0.5, 1.0, 1.5)):
        rng = seeding.rng(0, "test", "guide_pick", index)
        scene.reset(rng, distance, 20.0)
        assert _drive_expert(scene, rng), f"expert did not reach the stop band from {distance} m"
        x, y, _ = scene.object_in_base()
        band = scene.settings.band
        assert band.x_min <= x <= band.x_max and abs(y) <= band.y_max
        ik = scene.grasp_angles(scene.expert_grasp())
        assert ik.ok and ik.error < 1e-3
        outcome = scene.pick(ik.angles)
        picked += outcome.success
        if outcome.success:
            assert outcome.rise >= 0.05
    assert picked == 3


def test_a_grasp_beside_the_object_misses(scene):
    rng = seeding.rng(0, "test", "guide_pick", 10)
    scene.reset(rng, 0.55, 0.0)
    grasp = scene.expert_grasp()
    beside = experts.Grasp(grasp.position + np.array([0.0, 0.12, 0.0]), grasp.yaw)
    outcome = scene.pick(scene.grasp_angles(beside).angles)
    assert not outcome.success and outcome.reason == "missed"


def test_driving_into_even_the_flattest_object_is_a_collision(world):
    import dataclasses

    from pickbench.tasks.guide_pick.world import GuidePickScene

    scene = GuidePickScene(dataclasses.replace(world, objects=("random_009",)))  # 3.7 cm tall
    try:
        rng = seeding.rng(0, "test", "guide_pick", 11)
        scene.reset(rng, 0.5, 0.0)
        for _ in range(6):
            scene.drive("forward", rng)
        assert scene.collided
    finally:
        scene.close()


def test_turning_away_loses_the_object_from_view(scene):
    rng = seeding.rng(0, "test", "guide_pick", 12)
    scene.reset(rng, 1.0, 0.0)
    assert scene.object_in_view()
    for _ in range(9):
        scene.drive("turn_left", rng)
    assert not scene.object_in_view()


def test_a_distance_the_cameras_cannot_see_is_a_params_error_that_names_the_keys(scene):
    from pickbench.core.errors import ParamsError

    # 0.1 m: in front of the base, below the cameras' view of the floor whatever the bearing.
    with pytest.raises(ParamsError, match="bearing_deg.*distances.*guide_pick.camera"):
        scene.reset(seeding.rng(0, "test", "guide_pick", 13), 0.1, 25.0)


def test_grasp_yaw_folds_by_symmetry():
    assert experts.fold(math.radians(100), math.pi) == pytest.approx(math.radians(-80))
    assert experts.fold(math.radians(50), math.pi / 2) == pytest.approx(math.radians(-40))
    assert experts.fold(1.234, 0.0) == 0.0


def test_ik_reaches_a_top_down_pose():
    from pickbench.tasks.guide_pick.mobile import ARM_MOUNT

    kin = xarm.Kinematics(ARM_MOUNT)
    try:
        target = np.array([0.55, 0.05, 0.20])
        result = kin.inverse(target, xarm.top_down(0.7), seed=np.zeros(6))
        assert result.error < 1e-3
        reached, _ = kin.forward(result.angles)
        assert np.linalg.norm(reached - target) < 1e-3
    finally:
        kin.close()


def test_a_folded_arm_is_in_self_collision_and_its_grasp_poses_are_not(scene):
    # The check is for grasp poses (the arm reaching out and down); the driving tuck, folded at two joint
    # limits, overlaps its own convex collision hulls and is never checked. No expert grasp of 522 in the
    # paper-profile demos was flagged.
    kin = scene.kinematics
    rng = seeding.rng(0, "test", "self_collision")
    folded = [a for a in rng.uniform(kin.lower, kin.upper, (60, 6)) if kin.self_collision(a)]
    assert 3 <= len(folded) < 30  # some random poses fold the arm into itself, most do not
    scene.reset(seeding.rng(0, "test", "guide_pick", 12), 0.55, 0.0)
    grasp = scene.grasp_angles(scene.expert_grasp())
    assert grasp.ok and not kin.self_collision(grasp.angles)
    outcome = scene.pick(folded[0])  # a picking head that predicted a folded arm
    assert outcome.reason == "self_collision" and not outcome.success


def test_an_object_that_went_through_the_floor_ends_the_pick_with_that_fault(scene):
    import pybullet as p

    scene.reset(seeding.rng(0, "test", "guide_pick", 13), 0.55, 0.0)
    grasp = scene.grasp_angles(scene.expert_grasp()).angles
    # Tunnelling, made to happen: no contact between the object and the floor plane (body 0, loaded first).
    assert p.getBodyInfo(0, physicsClientId=scene.client)[1] == b"plane"
    p.setCollisionFilterPair(0, scene.object, -1, -1, 0, physicsClientId=scene.client)
    assert scene.pick(grasp).reason == "through_floor"


def test_drift_scale_scales_the_wheel_drift_and_zero_drives_exactly(paper_params, world):
    from pickbench.core import config
    from pickbench.tasks.guide_pick.world import GuidePickScene, world_settings

    section = config.load(["guide_pick"], paper_params).guide_pick
    assert world_settings(section, 2.5).drift == pytest.approx(tuple(2.5 * d for d in world.drift))
    assert min(world.drift) > 0  # the paper's drift, so that a scale of 0 below removes something
    errors = {}
    for scale in (0.0, 1.0):
        scene = GuidePickScene(world_settings(section, scale))
        try:
            rng = seeding.rng(0, "test", "guide_pick", 14)
            scene.reset(rng, 1.5, 0.0)
            start = scene.robot.xy.copy(), scene.robot.yaw
            scene.drive("forward", rng)
            moved = scene.robot.xy - start[0]
            errors[scale] = abs(np.hypot(*moved) - world.step_length) + abs(scene.robot.yaw - start[1])
        finally:
            scene.close()
    assert errors[0.0] < 1e-9 < errors[1.0]


def test_processes_share_one_folder_of_xarm_hulls_and_leave_nothing_else(tmp_path):
    """Processes started at once (a pool's workers) each load the arm from xarm.urdf_path, and leave behind
    only the one folder they share, complete (once a folder a process, removed at exit, which every worker
    stopped at the end of a pool outlived); a file missing from it is written again."""
    import os
    import subprocess
    import sys

    code = ("import pybullet as p; from pickbench.sim import xarm; c = p.connect(p.DIRECT); "
            "xarm.load(c, [0, 0, 0]); xarm.load(c, [1, 0, 0], visuals=False); print(xarm.urdf_path(), flush=True)")
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    # The last one ends as a stopped worker does, without its exit handlers.
    runs = [subprocess.Popen([sys.executable, "-c", code + end], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for end in ("", "", "; import os; os._exit(0)")]
    outputs = [run.communicate(timeout=300) for run in runs]
    assert all(run.returncode == 0 for run in runs), [err for _, err in outputs]
    paths = {out.strip() for out, _ in outputs}
    assert len(paths) == 1, paths
    folder = Path(paths.pop()).parent
    assert [entry.name for entry in tmp_path.iterdir()] == [folder.name]
    urdf = (folder / "xarm6_with_gripper_hulls.urdf").read_text()
    hulls = [Path(name) for name in re.findall(r'filename="([^"]+_hull\.stl)"', urdf)]
    assert hulls and all(hull.parent == folder and hull.stat().st_size > 84 for hull in hulls)
    assert not list(folder.glob(".*"))  # no temporary left
    assert folder.stat().st_mode & 0o077 == 0  # the user's own
    # A file taken by a cleaner of old temporary files is written again, the same bytes.
    kept = hulls[0].read_bytes()
    hulls[0].unlink()
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, timeout=300)
    assert hulls[0].read_bytes() == kept


def test_an_arm_loaded_with_some_links_visual_shapes_draws_the_others_as_their_collision_shapes():
    import pybullet as p

    client = p.connect(p.DIRECT)
    try:
        arm = xarm.load(client, [0, 0, 0], visuals=frozenset({"link_base", "left_finger"}))
        names = tuple(p.getJointInfo(arm, j, physicsClientId=client)[12].decode()
                      for j in range(p.getNumJoints(arm, physicsClientId=client)))
        assert names == xarm.LINKS
        files = {shape[1]: shape[4] for shape in p.getVisualShapeData(arm, physicsClientId=client)}
        assert files[0].endswith(b"/visual/base.stl") and files[9].endswith(b"/meshes/left_finger.STL")
        assert all(b"/collision/" in name or name.endswith(b"_hull.stl") for link, name in files.items()
                   if link not in (0, 9))
    finally:
        p.disconnect(client)
    with pytest.raises(ValueError, match="unknown xArm links .'gripper'.; valid: link_base, link1"):
        xarm.urdf_path(frozenset({"gripper"}))


def test_a_hull_taken_while_a_process_runs_is_written_again_before_its_next_load(tmp_path, monkeypatch):
    """A cleaner of old temporary files may take a hull during a long stage: the next load writes it again,
    where a new physics client would refuse the arm ("Cannot load URDF file") and stop the stage."""
    import tempfile

    import pybullet as p

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for load in range(2):  # each in a new client, as every episode is built (a client keeps the meshes it read)
        client = p.connect(p.DIRECT)
        try:
            xarm.load(client, [0, 0, 0], visuals=False)
        finally:
            p.disconnect(client)
        if load == 0:
            folder = Path(xarm.urdf_path(False)).parent
            assert folder.parent == tmp_path
            hull = sorted(folder.glob("*_hull.stl"))[0]
            kept = hull.read_bytes()
            hull.unlink()
    assert hull.read_bytes() == kept


def test_the_xarm_with_precomputed_hulls_collides_as_pybullet_datas_does():
    """xarm.urdf_path's STL hulls stand for pybullet_data's meshes: every link's bounding box is the same, and
    every vertex of each new hull lies within 0.05 mm of a vertex of the hull pybullet builds from the original
    mesh."""
    import pybullet as p

    from pickbench.core.catalogue import data_path

    client = p.connect(p.DIRECT)
    try:
        original, hulls = (p.loadURDF(path, [0, 0, 2.0 * k], useFixedBase=True, physicsClientId=client)
                           for k, path in enumerate((data_path(xarm.URDF), xarm.urdf_path())))
        assert xarm.urdf_path() != data_path(xarm.URDF)
        for link in range(-1, p.getNumJoints(original, physicsClientId=client)):
            box = [np.subtract(p.getAABB(body, link, physicsClientId=client), (0, 0, 2.0 * k))
                   for k, body in enumerate((original, hulls))]
            assert np.abs(box[0] - box[1]).max() < 1e-6, f"link {link}: {box}"
            old, new = (np.array(p.getMeshData(body, link, physicsClientId=client)[1]).reshape(-1, 3)
                        for body in (original, hulls))
            assert (len(old) == 0) == (len(new) == 0), f"link {link}: {len(old)} vertices, now {len(new)}"
            if not len(old):
                continue  # the fixed world link: no collision shape
            nearest = np.sqrt(((new[:, None] - old[None]) ** 2).sum(-1)).min(axis=1)
            assert nearest.max() < 5e-5, f"link {link}: a hull vertex {nearest.max() * 1000:.3f} mm from the original's"
    finally:
        p.disconnect(client)


# Evaluation trial 100 of guide_pick-densenet121 on the paper profile (2026-12-18): the motions the policy chose
# and the grasps its two picking heads predicted at the stop pose.
TRIAL_100_MOTIONS = ["turn_left", "forward", "turn_left"] + ["forward"] * 9
TRIAL_100_PAPER = [-0.030749573847739242, 0.9739108157593712, -1.0018524573226344, 0.003229537313976988,
                   0.0452827934446042, -0.06706400534651635]
TRIAL_100_PROJECTION = [-0.034944950532211, 0.9522559500501703, -1.0009137689045884, 0.023886485667469363,
                        0.04863373638483099, 0.8567545631302658]


def _trial_100_pick(scene, grasp, visuals: bool = True):
    rng = seeding.rng(1000, "evaluate", "guide_pick", 100)
    scene.reset(rng, 1.5, 25.0, visuals=visuals)
    for motion in TRIAL_100_MOTIONS:
        scene.drive(motion, rng)
    outcome = scene.pick(np.array(grasp))
    return outcome.reason, outcome.rise, scene.pose()


def _same(a, b) -> bool:
    return a[:2] == b[:2] and all(np.array_equal(x, y) for x, y in zip(a[2], b[2]))


def test_a_pick_ends_as_it_would_in_a_fresh_process_whatever_was_picked_before(world):
    """The paper head's pick of that trial, alone in a new scene and after the projection head's pick of the same
    trial: the same outcome to the last bit. While a scene kept its world from episode to episode (the object
    removed, the robot placed again) instead of emptying its client, the first ended "dropped" and the second
    "success"."""
    from pickbench.tasks.guide_pick.world import GuidePickScene

    fresh, used = GuidePickScene(world), GuidePickScene(world)
    try:
        alone = _trial_100_pick(fresh, TRIAL_100_PAPER)
        _trial_100_pick(used, TRIAL_100_PROJECTION)
        after = _trial_100_pick(used, TRIAL_100_PAPER)
    finally:
        fresh.close()
        used.close()
    assert _same(alone, after)


def test_a_trial_rebuilt_without_visuals_picks_bit_for_bit_as_with_them_and_cannot_be_observed(scene):
    """rollout.rebuild drives and picks in scenes without the arm's visual shapes: the physics must not notice."""
    scene.arm_visuals = True  # the observed scene with the arm's visual shapes, which the cameras do not need here
    for grasp in (TRIAL_100_PAPER, TRIAL_100_PROJECTION):
        with_visuals = _trial_100_pick(scene, grasp)
        assert _same(_trial_100_pick(scene, grasp, visuals=False), with_visuals)
    with pytest.raises(RuntimeError, match="without the arm's visual shapes"):
        scene.observe()


def _arm_draws_its_visual_meshes(scene) -> bool:
    """Whether the arm is drawn with its visual meshes; without them pybullet draws its collision shapes."""
    import pybullet as p

    return any(b"/visual/" in shape[4] for shape in p.getVisualShapeData(scene.robot.arm.id,
                                                                         physicsClientId=scene.client))


def test_the_tucked_arm_is_out_of_view_so_the_robot_observes_without_its_visual_shapes_to_the_same_bits(world):
    """An observing robot loads its arm without the visual shapes when observed_arm_visuals finds no link
    of the tucked arm in either camera's widened view: every stereo pair is the one the full arm gives, at its
    start, after driving (the motors hold the tuck) and placed off a stop pose as the demos' extra views are."""
    from pickbench.tasks.guide_pick.world import GuidePickScene

    lean, full = GuidePickScene(world), GuidePickScene(world)
    full.arm_visuals = True  # as if the arm could be seen: all of its visual shapes loaded
    try:
        assert lean.arm_visuals == frozenset()
        for index, distance in enumerate((0.5, 1.0, 1.5)):
            rngs = [seeding.rng(0, "test", "guide_pick", 40 + index) for _ in range(2)]
            for scene, rng in zip((lean, full), rngs):
                scene.reset(rng, distance, 10.0)
            assert not _arm_draws_its_visual_meshes(lean) and _arm_draws_its_visual_meshes(full)
            for motion in ("forward", "turn_left", "left", None):
                assert np.array_equal(lean.observe(), full.observe()), (distance, motion)
                for scene, rng in zip((lean, full), rngs):
                    if motion is None:
                        scene.robot.place(scene.robot.xy + [0.03, -0.02], scene.robot.yaw + 0.05)
                    else:
                        scene.drive(motion, rng)
            assert np.array_equal(lean.observe(), full.observe())
    finally:
        lean.close()
        full.close()


def test_a_camera_that_sees_the_tucked_arm_keeps_its_visual_shapes(world):
    from dataclasses import replace

    from pickbench.sim.camera import StereoCamera
    from pickbench.tasks.guide_pick.world import GuidePickScene

    behind = replace(world, camera=StereoCamera((-0.4, 0.0, 0.5), 0.12, 5.0, 60.0, 64))  # behind the arm, ahead
    scene = GuidePickScene(behind)
    try:
        assert scene.arm_visuals
        scene.reset(seeding.rng(0, "test", "guide_pick", 50), 1.0, 10.0)
        assert _arm_draws_its_visual_meshes(scene)
    finally:
        scene.close()
