"""The open object set: objects by name from pybullet_data or a file, whether each can be grasped (tried in
physics, cached), and the wide set's rule."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from pickbench.core import config
from pickbench.core.errors import ParamsError
from pickbench.tasks.cobot_grasp import graspable
from pickbench.tasks.cobot_grasp import world as cobot_grasp
from pickbench.core.pool import WORKERS_ENV
from tools import oracle, wide_set


@pytest.fixture(scope="module")
def world(paper_params):
    return graspable.trial_world(config.load(["cobot_grasp"], paper_params).cobot_grasp)


def test_objects_are_tried_with_the_committed_grasp_physics_whatever_the_params_say(paper_params):
    """TRIAL_PHYSICS is the committed recipe (conf/cobot_grasp_physics.yaml), held apart from the params so that a
    grasp physics experiment leaves the valid objects as they are."""
    physics = config.load(["cobot_grasp_physics"], paper_params).cobot_grasp_physics
    assert graspable.TRIAL_PHYSICS == cobot_grasp.world_settings(
        config.load(["cobot_grasp"], paper_params).cobot_grasp, physics=physics).physics


def test_a_file_of_ones_own_is_spawned_and_grasped_like_pybullet_datas_objects(world, tmp_path, monkeypatch):
    """A 4 x 4 x 3 cm box of one's own URDF, named by its path: it stands on the table where it was put and the
    oracle lifts it, as it does pybullet_data's random_042 (the wide set's, lifted in every try)."""
    box = tmp_path / "box.urdf"
    box.write_text('<robot name="box"><link name="box"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" '
                   'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial><visual><geometry><box size="0.04 0.04 0.03"/>'
                   '</geometry></visual><collision><geometry><box size="0.04 0.04 0.03"/></geometry></collision>'
                   '</link></robot>')
    monkeypatch.chdir(tmp_path)
    found = graspable.graspabilities(["box.urdf", "random_042"], world)
    assert found["random_042"].lifts == graspable.TRIES and found["random_042"].problem is None
    assert found["box.urdf"].lifts >= graspable.LIFTS_NEEDED and found["box.urdf"].problem is None
    scene = cobot_grasp.CobotScene(dataclasses.replace(world, seen=("box.urdf",), objects_min=1, objects_max=1))
    try:
        state = scene.reset(np.random.default_rng(0), ("box.urdf",))
        assert state["names"] == ["box.urdf"] and state["centres"][0][2] == pytest.approx(cobot_grasp.TABLE_TOP + 0.015, abs=2e-3)
    finally:
        scene.close()


def test_a_tried_object_is_answered_from_the_cache_and_its_key_follows_its_settings(world, monkeypatch):
    first = graspable.graspabilities(["cube"], world)["cube"]

    def no_more_tries(name, world):
        raise AssertionError(f"{name} was tried again")

    monkeypatch.setattr(graspable, "_try", no_more_tries)
    assert graspable.graspabilities(["cube"], world)["cube"] == first
    # Another grasp height is another trial: not answered from the first's file.
    higher = dataclasses.replace(world, grasp_height=world.grasp_height + 0.01)
    assert graspable._cache_path("cube", higher) != graspable._cache_path("cube", world)


def test_an_object_the_oracle_cannot_lift_is_refused_with_its_reason_and_its_sets(paper_params, tmp_path):
    data = yaml.safe_load(paper_params.read_text())
    data["cobot_grasp"]["unseen"] = ["screwdriver", "random_036"]
    data["guide_pick"]["objects"] = ["duck", "random_036"]
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParamsError) as error:
        graspable.check(config.load(["guide_pick", "cobot_grasp", "cobot_grasp_hard"], path))
    assert ("random_036 (guide_pick.objects, cobot_grasp.unseen): the oracle's grasp from above lifted it in only 4 of "
            "8 tries (dropped 4); 7 are needed, and it does not stand still on the table: it moved 6.1 cm in 1 s "
            "after settling") in str(error.value)
    assert "screwdriver" not in str(error.value)


def test_the_wide_set_is_the_one_its_rule_chooses(paper_params, world):
    """conf/cobot_grasp.yaml's wide list is what tools/wide_set.py's rule gives for the committed world: every
    random_urdfs object up to its last, outside the other sets, is in it exactly when the oracle lifted it in every
    try and it stood still."""
    wide = config.load(["cobot_grasp"], paper_params).cobot_grasp.wide
    chosen, tried = wide_set.wide_set(world)
    assert tuple(chosen) == wide and len(wide) >= 20
    assert not set(wide) & (set(world.seen) | set(world.unseen))
    left_out = [name for name in tried if name not in wide and name < wide[-1]]
    assert left_out and all(tried[name].lifts < graspable.TRIES or tried[name].problem for name in left_out)
    assert all(tried[name].lifts == graspable.TRIES and tried[name].problem is None for name in wide)


def test_the_oracle_s_table_counts_every_try_of_each_object_in_its_set(paper_params, monkeypatch, tmp_path):
    """tools/oracle.py on two objects of two sets, three tries each, in one process: every try counted once, by
    reason, in the sets' order; and the table names each object below the goal."""
    monkeypatch.setenv(WORKERS_ENV, "1")
    params = config.load(["cobot_grasp", "cobot_grasp_physics"], paper_params)
    world = cobot_grasp.task_world(params, "cobot_grasp", params.cobot_grasp_physics)
    rows = oracle.measure(world, {"seen": ["duck"], "unseen": ["screwdriver"]}, 3)
    assert [(r["object"], r["set"], r["tries"]) for r in rows] == [("duck", "seen", 3), ("screwdriver", "unseen", 3)]
    for row in rows:
        assert sum(row["outcomes"].values()) == 3 and row["outcomes"].get("success", 0) == row["lifted"]
    rows[1] |= {"lifted": 1, "outcomes": {"dropped": 2, "success": 1}}
    text = oracle.table(rows, "python -m tools.oracle --tries 3")
    below = "screwdriver" if rows[0]["lifted"] == 3 else "duck, screwdriver"
    assert f"Below 98%: {below}." in text
    assert "| screwdriver | unseen | 1/3 = 33.3 % | 6-79 % | dropped 2 |" in text

