"""Same params, same results: whatever the number of worker processes, and never a demo's seed in evaluation."""
from __future__ import annotations

import dataclasses

import numpy as np

from pickbench import cobot_scenes, config, demos, rollout, seeding, store
from pickbench.sim import cobot_grasp


def test_demos_do_not_depend_on_the_number_of_workers(paper_params, world, tmp_path):
    settings = config.load(["demos"], paper_params).demos.guide_pick
    outputs = {}
    for workers in (1, 2):
        small = dataclasses.replace(settings, episodes=3, workers=workers, shard_size=10, extra_stop_views=1)
        demos.record(world, small, seed=5, out_dir=tmp_path / f"w{workers}")
        outputs[workers] = store.read_all(tmp_path / f"w{workers}")
    assert outputs[1].keys() == outputs[2].keys()
    for key in outputs[1]:
        np.testing.assert_array_equal(outputs[1][key], outputs[2][key], err_msg=key)


def test_evaluation_streams_never_repeat_a_demo_stream(paper_params):
    """The stages' own seeding: trials (evaluate.seed) and episodes (seed) draw different streams, even where
    the two seeds are equal, because the stage's name is part of every seed."""
    params = config.load(["seed", "evaluate"], paper_params)
    assert rollout.STAGE != demos.STAGE and rollout.TASK == demos.TASK
    for evaluate_seed in (params.evaluate.seed, params.seed):
        demo = {tuple(seeding.rng(params.seed, demos.STAGE, demos.TASK, i).integers(0, 2**62, 4)) for i in range(500)}
        trials = {tuple(seeding.rng(evaluate_seed, rollout.STAGE, rollout.TASK, i).integers(0, 2**62, 4))
                  for i in range(500)}
        assert not demo & trials


def test_cobot_demos_are_byte_identical_with_one_or_two_workers(paper_params, tmp_path):
    world = cobot_grasp.world_settings(config.load(["cobot_grasp"], paper_params).cobot_grasp)
    settings = config.load(["demos"], paper_params).demos.cobot_grasp
    shards = {}
    for workers in (1, 2):
        small = dataclasses.replace(settings, episodes=4, shard_size=3, workers=workers)
        cobot_scenes.record(world, small, seed=5, out_dir=tmp_path / f"w{workers}")
        shards[workers] = [entry["sha256"] for entry in store.read_manifest(tmp_path / f"w{workers}")["shards"]]
    assert len(shards[1]) == 2 and shards[1] == shards[2]


def test_cobot_evaluation_scenes_never_repeat_a_demo_scene(paper_params):
    """cobot_grasp's scenes: demos draw from (seed, "demos", index), evaluation from (evaluate.seed, "evaluate",
    index); the streams differ even where the seeds are equal."""
    from pickbench import cobot_rollout

    params = config.load(["seed", "evaluate"], paper_params)
    for evaluate_seed in (params.evaluate.seed, params.seed):
        demo = {tuple(seeding.rng(params.seed, "demos", cobot_scenes.TASK, i).integers(0, 2**62, 4)) for i in range(800)}
        scenes = {tuple(seeding.rng(evaluate_seed, cobot_rollout.STAGE, cobot_scenes.TASK, i).integers(0, 2**62, 4))
                  for i in range(300)}
        assert cobot_rollout.STAGE != "demos" and not demo & scenes
