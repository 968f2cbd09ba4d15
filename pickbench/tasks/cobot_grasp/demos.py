"""cobot_grasp scenes in worker processes: rendered (RGB + depth) for the demos and for the evaluation, and
grasped by the oracle (demos) or by a policy's chosen actions (evaluation).

A scene is drawn from the generator of (seed, stage, task, index) in a fresh simulation, so the same index
gives the same scene in any process: the result does not depend on the number of workers.
"""
from __future__ import annotations

import time

import numpy as np

from pickbench.core import seeding, store
from pickbench.core.pool import WorkerPool
from pickbench.core.progress import Progress
from pickbench.core.schema import MAX_OBJECTS
from pickbench.sim import render
from pickbench.tasks.cobot_grasp.world import CobotScene, CobotWorld, GraspOutcome, oracle_yaw, task_world

TASK = "cobot_grasp"

_scene: CobotScene | None = None


def _init_worker(world: CobotWorld) -> None:
    global _scene
    _scene = CobotScene(world)


def pool(world: CobotWorld, stage: str, most: int | None = None) -> WorkerPool:
    """Worker processes that each hold one scene of the world (stage for the message if one dies; at most `most`
    of them where given)."""
    return WorkerPool(_init_worker, (world,), stage, most)


def scene_arrays(state: dict, object_set: tuple[str, ...], rgb: np.ndarray, depth: np.ndarray) -> dict:
    """One scene as fixed-size arrays: the image pair (RGB, depth on three channels) and its objects, padded
    to MAX_OBJECTS (NaN, or -1 for the object index)."""
    n = len(state["names"])
    pad = MAX_OBJECTS - n
    return {
        "images": np.stack([rgb, np.repeat(depth[:, :, None], 3, axis=2)]),
        "count": np.int8(n),
        "objects": np.array([object_set.index(name) for name in state["names"]] + [-1] * pad, np.int8),
        "centres": np.concatenate([state["centres"], np.full((pad, 3), np.nan)]).astype(np.float32),
        "narrow_yaws": np.concatenate([state["narrow_yaws"], np.full(pad, np.nan)]).astype(np.float32),
        "symmetries": np.concatenate([state["symmetries"], np.full(pad, np.nan)]).astype(np.float32),
    }


def _reset(job, visuals: bool = True) -> tuple[dict, tuple[str, ...]]:
    seed, stage, index, object_set, *run = job  # run: the training seed whose head the scene is for, if any
    return _scene.reset(seeding.rng(seed, stage, TASK, index, *run), object_set, visuals), object_set


def render_job(job) -> dict:
    """(seed, stage, index, object_set[, training seed]) -> the scene's arrays."""
    state, object_set = _reset(job)
    return scene_arrays(state, object_set, *_scene.observe())


def grasp_job(job) -> tuple[np.ndarray, list[GraspOutcome]]:
    """((seed, stage, index, object_set[, training seed]), actions) -> the scene's object centres and the outcome
    of each action (x, y, yaw), each executed in the scene rebuilt from its seed.

    Rebuilt, not restored: pybullet's restoreState does not bring back all the solver carries from step to
    step (its contact cache, we believe). Measured: the same grasp after a restore ended up to 9 mm away from
    where it ended in a fresh scene, and elsewhere again after another head's grasp, so a head's outcome
    depended on the heads before it. A rebuilt scene is bit-identical whatever the process ran before
    (tests/test_determinism.py), so each head grasps the very trial it would grasp alone.
    """
    scene_job, actions = job
    state, _ = _reset(scene_job, visuals=False)  # never rendered: see CobotScene.reset
    outcomes = []
    for k, (x, y, yaw) in enumerate(actions):
        if k and not np.array_equal(_reset(scene_job, visuals=False)[0]["centres"], state["centres"]):
            raise RuntimeError(f"scene {scene_job[2]} was not rebuilt identically for its grasp {k + 1}: the "
                               f"simulation is not deterministic here")
        outcomes.append(_scene.grasp(float(x), float(y), float(yaw)))
    return state["centres"], outcomes


def _demo_job(job) -> tuple[dict, str, int]:
    """A demo scene: rendered, then grasped by the oracle at its first object's true centre, turned across
    the object's narrowest width (it tests the grasp, the gripper and the physics before anything learns).
    Returns the scene's arrays, the oracle's outcome and the scene's distractor boxes."""
    arrays = render_job(job)
    x, y, _ = arrays["centres"][0]
    yaw = oracle_yaw(float(arrays["narrow_yaws"][0]), float(arrays["symmetries"][0]))
    return arrays, _scene.grasp(float(x), float(y), yaw).reason, len(_scene.distractors)


def record(world: CobotWorld, demos, seed: int, out_dir) -> dict:
    """demos.episodes scenes of the seen set into shards in out_dir (atomically); returns the stage's metrics."""
    start = time.perf_counter()
    jobs = [(seed, "demos", i, world.seen) for i in range(demos.episodes)]
    oracle: dict[str, int] = {}
    counts = np.zeros(MAX_OBJECTS + 1, int)
    boxes: dict[int, int] = {}
    with store.atomic_dir(out_dir) as tmp, pool(world, f"demos {TASK}") as workers:
        writer = store.ShardWriter(tmp, {"task": TASK, "objects": list(world.seen), "slots": ["rgb", "depth"]})
        buffer: list[dict] = []

        def flush():
            if buffer:
                writer.write({k: np.stack([b[k] for b in buffer]) for k in buffer[0]})
                buffer.clear()

        for arrays, reason, distractors in Progress(workers.map(_demo_job, jobs), total=len(jobs),
                                                desc="demos cobot_grasp", unit="scene"):
            oracle[reason] = oracle.get(reason, 0) + 1
            boxes[distractors] = boxes.get(distractors, 0) + 1
            counts[int(arrays["count"])] += 1
            buffer.append(arrays)
            if len(buffer) >= demos.shard_size:
                flush()
        flush()
        writer.close()
    metrics = {
        "episodes": demos.episodes,
        "samples": demos.episodes,
        "expert_success_rate": oracle.get("success", 0) / demos.episodes,
        "oracle_outcomes": dict(sorted(oracle.items())),
        "objects_per_scene": {str(k): int(c) for k, c in enumerate(counts) if c},
        "seconds": time.perf_counter() - start,
    }
    if world.look is not None:  # the harder scenes: how many distractor boxes found room
        metrics["distractors_per_scene"] = {str(k): c for k, c in sorted(boxes.items())}
    return metrics


def stage_sections(task: str) -> list[str]:
    """The params sections demos@<task> reads: cobot_grasp and its harder variant share cobot_grasp's demos
    settings; the oracle grasps every scene once (cobot_grasp_physics)."""
    return ["seed", task, "cobot_grasp_physics", "demos"]


def stage(task: str, params) -> dict:
    """demos@<task>: the rendered scenes, each grasped by the oracle, into data/demos/<task>/; the metrics."""
    world = task_world(params, task, params.cobot_grasp_physics)
    metrics = record(world, params.demos.cobot_grasp, params.seed, f"data/demos/{task}")
    return metrics | {"renderer": render.description(world.camera.renderer)}
