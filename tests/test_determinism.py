"""Same params, same results: whatever the number of worker processes, and never a demo's seed in evaluation."""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import random
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from pickbench.core import config, machine, seeding, store
from pickbench.core.pool import WORKERS_ENV
from pickbench.tasks.cobot_grasp import demos as cobot_scenes
from pickbench.tasks.cobot_grasp import world as cobot_grasp
from pickbench.tasks.guide_pick import demos
from pickbench.tasks.guide_pick import evaluate as rollout
from tools.lock import differences, lock_stages, stage_result, untimed

from conftest import copy_paths, run


def test_demos_do_not_depend_on_the_number_of_workers(paper_params, world, tmp_path, monkeypatch):
    settings = config.load(["demos"], paper_params).demos.guide_pick
    outputs = {}
    for workers in (1, 2):
        monkeypatch.setenv(WORKERS_ENV, str(workers))
        small = dataclasses.replace(settings, episodes=3, shard_size=10, extra_stop_views=1)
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


def test_cobot_demos_are_byte_identical_with_one_or_two_workers(paper_params, tmp_path, monkeypatch):
    params = config.load(["cobot_grasp", "cobot_grasp_physics", "demos"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp, physics=params.cobot_grasp_physics)
    settings = params.demos.cobot_grasp
    shards = {}
    for workers in (1, 2):
        monkeypatch.setenv(WORKERS_ENV, str(workers))
        small = dataclasses.replace(settings, episodes=4, shard_size=3)
        cobot_scenes.record(world, small, seed=5, out_dir=tmp_path / f"w{workers}")
        shards[workers] = [entry["sha256"] for entry in store.read_manifest(tmp_path / f"w{workers}")["shards"]]
    assert len(shards[1]) == 2 and shards[1] == shards[2]


def _object_poses(scene) -> np.ndarray:
    import pybullet as p

    return np.array([np.concatenate(p.getBasePositionAndOrientation(b, physicsClientId=scene.client))
                     for b in scene.bodies])


@pytest.mark.parametrize("task", ["cobot_grasp", "cobot_grasp_hard"])
def test_a_cobot_scene_and_a_heads_grasp_are_bit_identical_after_other_scenes_and_other_heads(task, paper_params):
    """A head's grasp is the trial it would grasp alone, in a fresh process: its images and its grasp are the
    same to the last bit after the worker ran another scene and after another head grasped the same scene
    first (the evaluation runs every head on each scene). pybullet's restoreState failed this: 5 mm apart on
    the plain scene."""
    params = config.load(["cobot_grasp", "cobot_grasp_hard", "cobot_grasp_physics"], paper_params)
    world = cobot_grasp.task_world(params, task, params.cobot_grasp_physics)
    job, other_scene = (0, "evaluate", 0, world.seen), (0, "evaluate", 1, world.seen)
    cobot_scenes._init_worker(world)
    try:
        x, y, _ = cobot_scenes._reset(job)[0]["centres"][0]
        action, beside = (x, y, 0.0), (x + 0.01, y - 0.005, 0.3)
        cobot_scenes._scene.close()
        cobot_scenes._init_worker(world)  # a fresh client: the grasp as the first scene of a process
        _, [alone] = cobot_scenes.grasp_job((job, [action]))
        end_alone = _object_poses(cobot_scenes._scene)
        cobot_scenes._scene.close()
        cobot_scenes._init_worker(world)
        images = cobot_scenes.render_job(job)["images"]
        cobot_scenes.grasp_job((other_scene, [beside]))
        np.testing.assert_array_equal(cobot_scenes.render_job(job)["images"], images)
        _, [first, second] = cobot_scenes.grasp_job((job, [beside, action]))
        assert (second.reason, second.rise) == (alone.reason, alone.rise)
        np.testing.assert_array_equal(_object_poses(cobot_scenes._scene), end_alone)
        assert alone.success and first.rise != alone.rise  # two different grasps, the second one a lift
    finally:
        cobot_scenes._scene.close()


def test_a_settled_cobot_scene_does_not_depend_on_the_scenes_before_it_in_its_client(paper_params):
    """Every scene starts from resetSimulation. Scene 30 of the paper evaluation as it was drawn before training
    seeds (three objects, two of them close) is the one that caught a client keeping its arm loaded between
    scenes: it settled 3e-5 m apart
    after any other scene, as the broadphase's history changed the solver's order."""
    world = cobot_grasp.task_world(config.load(["cobot_grasp"], paper_params), "cobot_grasp")
    seed = config.load(["evaluate"], paper_params).evaluate.seed
    centres = []
    for before in ([], [0]):
        scene = cobot_grasp.CobotScene(world)
        try:
            for index in before + [30]:
                state = scene.reset(seeding.rng(seed, "evaluate", cobot_scenes.TASK, index), world.seen)
            centres.append(state["centres"])
        finally:
            scene.close()
    np.testing.assert_array_equal(centres[0], centres[1])


def test_cobot_evaluation_scenes_never_repeat_a_demo_scene(paper_params):
    """cobot_grasp's scenes: demos draw from (seed, "demos", index), evaluation from (evaluate.seed, "evaluate",
    index); the streams differ even where the seeds are equal."""
    from pickbench.tasks.cobot_grasp import evaluate as cobot_rollout

    params = config.load(["seed", "evaluate", "demos", "cobot_grasp"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp)
    for evaluate_seed in (params.evaluate.seed, params.seed):
        demo = {tuple(seeding.rng(params.seed, "demos", cobot_scenes.TASK, i).integers(0, 2**62, 4))
                for i in range(params.demos.cobot_grasp.episodes)}
        # The evaluation's own jobs, the unseen scenes' among them.
        jobs, sets = cobot_rollout.scene_jobs(world, params.evaluate.cobot_grasp, evaluate_seed, (0, 1, 2))
        assert set(sets) == {"seen", "unseen", "wide"}
        scenes = {tuple(seeding.rng(seed, stage, cobot_scenes.TASK, index, run).integers(0, 2**62, 4))
                  for seed, stage, index, _, run in jobs}
        assert len(scenes) == len(jobs) and not demo & scenes


@contextlib.contextmanager
def global_rngs_untouched():
    """Fails when the block draws from Python's, numpy's or torch's global generator (every draw must come from
    a generator seeded from (seed, stage, task, index), so that a result never depends on what ran before)."""
    random.seed(1234)
    np.random.seed(1234)
    torch.manual_seed(1234)
    python, numpy_state, torch_state = random.getstate(), np.random.get_state(), torch.get_rng_state()
    yield
    assert random.getstate() == python, "a draw from Python's global random"
    assert np.array_equal(np.random.get_state()[1], numpy_state[1]) and np.random.get_state()[2] == numpy_state[2], \
        "a draw from numpy's global generator (np.random.<function>)"
    assert torch.equal(torch.get_rng_state(), torch_state), "a draw from torch's global generator (no generator=)"


# The stages' main processes, on the tiny copy's data (the worker processes start fresh under spawn: a global
# draw there would show in the 1-versus-2-workers tests above).
IN_PROCESS = [("features", "cobot_grasp", "mnasnet1_0", ["data/demos/cobot_grasp"]),
              ("train", "cobot_grasp", "mnasnet1_0", ["data/demos/cobot_grasp", "data/features/cobot_grasp/mnasnet1_0"]),
              ("evaluate", "cobot_grasp", "mnasnet1_0", ["data/features/cobot_grasp/mnasnet1_0",
                                                         "data/models/cobot_grasp/mnasnet1_0"]),
              ("train", "guide_pick", "mobilenet_v2", ["data/demos/guide_pick", "data/features/guide_pick/mobilenet_v2"]),
              ("evaluate", "guide_pick", "mobilenet_v2", ["data/features/guide_pick/mobilenet_v2",
                                                          "data/models/guide_pick/mobilenet_v2"])]


@pytest.mark.parametrize("stage,task,backbone,inputs", IN_PROCESS, ids=[f"{s}-{t}" for s, t, _, _ in IN_PROCESS])
def test_no_stage_draws_from_a_global_generator(stage, task, backbone, inputs, reproduced, root, tmp_path,
                                                monkeypatch):
    import importlib

    copy_paths(reproduced, tmp_path, [*inputs, "params.yaml"])
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(root))  # the stages package
    main = importlib.import_module(f"stages.{stage}").main
    with global_rngs_untouched():
        main(task, backbone)


def test_guide_pick_heads_do_not_depend_on_the_thread_count(reproduced, root, env, tmp_path):
    """train@guide_pick with torch's default thread count set to 1 and to 3 (OMP_NUM_THREADS, as on machines with
    that many cores) writes the tiny run's checkpoints byte for byte: each seed trains on one thread of its own."""
    pair = "data/models/guide_pick/mobilenet_v2"

    def digests(repo: Path) -> dict[str, str]:
        return {f.name: store.file_sha256(f) for f in sorted((repo / pair).glob("seed*.pt"))}

    expected = digests(reproduced)
    assert expected
    for threads in ("1", "3"):
        copy = tmp_path / f"threads{threads}"
        copy_paths(reproduced, copy, ["data/demos/guide_pick", "data/features/guide_pick/mobilenet_v2", "params.yaml"])
        run([sys.executable, "-m", "stages.train", "guide_pick", "mobilenet_v2"], copy,
            {**env, "OMP_NUM_THREADS": threads, "PYTHONPATH": str(root)})
        assert digests(copy) == expected, f"{threads} threads"


# One branch of each task.
BRANCHES = ["demos@guide_pick", "features@guide_pick-mobilenet_v2", "train@guide_pick-mobilenet_v2",
            "evaluate@guide_pick-mobilenet_v2", "demos@cobot_grasp", "features@cobot_grasp-mnasnet1_0",
            "train@cobot_grasp-mnasnet1_0", "evaluate@cobot_grasp-mnasnet1_0"]


def test_a_second_fresh_copy_with_two_workers_gives_the_same_results(second_run, reproduced):
    """One branch of each task again, in another fresh copy, with pools of two worker processes where the tiny
    run ran each pool's jobs in the stage's own process (conftest's second run, reproduced beside the tiny run):
    every output byte-identical and every metric equal, timings aside."""
    assert differences(second_run, reproduced, BRANCHES) == []
    assert set(lock_stages(second_run)) == {"check_params", *BRANCHES}  # what the second run's targets need


def _by_seed(repo: Path, task: str, backbone: str) -> dict[int, dict]:
    """Per training seed of a pair: its checkpoint's digest, its train metrics and its trials' rows."""
    import pandas as pd

    name = f"{task}-{backbone}"
    train = json.loads((repo / "reports" / "metrics" / "train" / f"{name}.json").read_text())
    rows = pd.read_csv(repo / "reports" / "plots" / "evaluate" / f"{name}.csv")
    return {m["seed"]: {"model": store.file_sha256(repo / "data" / "models" / task / backbone / f"seed{m['seed']}.pt"),
                        "train": untimed(m), "trials": rows[rows["seed"] == m["seed"]].to_dict("records")}
            for m in train["by_seed"]}


def test_adding_a_training_seed_leaves_the_other_seeds_models_and_trials_as_they_were(reproduced_copy, env):
    """train.seeds from 2 to 3 (as `dvc exp run -S train.seeds=3` sets it): no demos or features run again; each
    pair's train and evaluate stages do (one stage trains and evaluates all of its pair's seeds), and seeds 0 and 1
    come out bit for bit as before, seed 2 beside them with trials of its own."""
    import yaml

    repo, pairs = reproduced_copy, [("guide_pick", "mobilenet_v2"), ("cobot_grasp", "mnasnet1_0")]
    before = {pair: _by_seed(repo, *pair) for pair in pairs}
    params = yaml.safe_load((repo / "params.yaml").read_text())
    assert params["train"]["seeds"] == 2
    params["train"]["seeds"] = 3
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    out = run(["dvc", "repro", *(f"evaluate@{task}-{backbone}" for task, backbone in pairs)], repo, env)
    ran = set(re.findall(r"Running stage '([^']+)'", out))
    assert ran == {"check_params"} | {f"{stage}@{task}-{backbone}" for stage in ("train", "evaluate")
                                      for task, backbone in pairs}, out
    for pair in pairs:
        after = _by_seed(repo, *pair)
        assert sorted(after) == [0, 1, 2], pair
        for seed in (0, 1):
            assert after[seed] == before[pair][seed], (pair, seed)
        assert after[2]["model"] != after[0]["model"] and after[2]["trials"] != after[0]["trials"], pair


# The tiny pipeline's outputs by stage, as recorded (tests/tiny_outputs.json), per machine class. The report's are
# left out: its tables and cost figure show the run's measured speeds.
RECORD = Path(__file__).with_name("tiny_outputs.json")
RECORD_ENV = "PICKBENCH_RECORD_TINY"
UNRECORDED = {"report"}
SAME_ON_EVERY_CPU = "demos@"  # the scripted demos; bf16 features, and so training and evaluation, differ by CPU


def output_digests(repo: Path) -> dict[str, dict[str, str]]:
    """{stage: {output: digest}}: a data output's md5 from dvc.lock, a metrics file's sha256 without timings."""
    stages = lock_stages(repo)
    return {stage: {path: value if isinstance(value, str) else
                    hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()
                    for path, value in stage_result(repo, stage, stages).items()}
            for stage in sorted(stages) if stage not in UNRECORDED}


def test_the_tiny_pipeline_gives_the_recorded_outputs(reproduced):
    """Every stage's outputs bit for bit as recorded: a change that moves no computation (a reorganisation, a
    faster path) must leave them so. On a machine class the record holds, every stage is compared; on another,
    the demos only. A change meant to change outputs rewrites this class's record, and says why in its commit:
    PICKBENCH_RECORD_TINY=1 .venv/bin/python -m pytest tests/test_determinism.py -k recorded"""
    here = machine.machine_class(machine.cpu()[1])
    record = json.loads(RECORD.read_text()) if RECORD.exists() else {}
    digests = output_digests(reproduced)
    if os.environ.get(RECORD_ENV):
        RECORD.write_text(json.dumps({**record, here: digests}, indent=1, sort_keys=True) + "\n")
        return
    assert record, f"{RECORD.name} is missing: write it with {RECORD_ENV}=1"
    expected = record.get(here) or next(iter(record.values()))
    if here not in record:
        digests = {k: v for k, v in digests.items() if k.startswith(SAME_ON_EVERY_CPU)}
        expected = {k: v for k, v in expected.items() if k.startswith(SAME_ON_EVERY_CPU)}
    changed = sorted(k for k in expected.keys() | digests.keys() if expected.get(k) != digests.get(k))
    assert not changed, (f"the tiny pipeline's outputs differ from {RECORD.name} ({here}) in {changed}; if the change "
                         f"is meant to change them, rewrite the record with {RECORD_ENV}=1")
