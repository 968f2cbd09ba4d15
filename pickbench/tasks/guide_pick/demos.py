"""Scripted demonstrations: the experts drive and pick in pybullet while the stereo camera records.

Noise injection (DART-style): with probability noise_prob a random motion is executed instead of the
expert's, but the expert's is always the label, so the data covers recovery from drifted states.
Episodes run in worker processes, each seeded by its index: the output does not depend on the worker count.
"""
from __future__ import annotations

import math
import time

import numpy as np

from pickbench.core import seeding, store
from pickbench.core.pool import WorkerPool
from pickbench.core.progress import Progress
from pickbench.sim import render
from pickbench.tasks.guide_pick.mobile import MOTIONS, to_world
from pickbench.tasks.guide_pick.world import GuidePickScene, WorldSettings, world_settings

STAGE = "demos"
TASK = "guide_pick"
NO_PICK = np.full(6, np.nan, dtype=np.float32)
JITTER_M, JITTER_DEG = 0.04, 5.0  # how far the extra stop views stand off the stop pose

_scene: GuidePickScene | None = None


def _init_worker(settings: WorldSettings) -> None:
    global _scene
    _scene = GuidePickScene(settings)


def _jitter(scene: GuidePickScene, rng, stop_xy, stop_yaw, reach: float, turn: float) -> None:
    """Put the robot a little off its stop pose (robot frame offsets up to `reach` m and `turn` rad)."""
    dx, dy = rng.uniform(-reach, reach, 2)
    scene.robot.place(to_world(stop_xy, stop_yaw, (dx, dy))[:2], stop_yaw + rng.uniform(-turn, turn))


def record_episode(scene: GuidePickScene, demos, seed: int, index: int) -> dict:
    """One expert episode: every stereo pair seen with the expert's motion; at the stop pose the grasp.

    At the stop pose, demos.extra_stop_views more pairs are recorded from poses a few centimetres and
    degrees off it, each labelled by the experts there (more picking samples for the same physics).
    """
    rng = seeding.rng(seed, STAGE, TASK, index)
    distance = float(rng.uniform(demos.distance_min, demos.distance_max))
    drawn = scene.reset(rng, distance, demos.bearing_deg)
    images, labels, angles, grasps, reached = [], [], [], [], []

    def record_view() -> str:
        images.append(scene.observe())
        label = scene.expert_motion()
        labels.append(MOTIONS.index(label))
        if label == "stop":
            grasp = scene.expert_grasp()
            ik = scene.grasp_angles(grasp)
            angles.append(ik.angles.astype(np.float32))
            grasps.append(np.array([*grasp.position, grasp.yaw], np.float32))
            reached.append(ik.ok)
        else:
            angles.append(NO_PICK)
            grasps.append(np.full(4, np.nan, np.float32))
            reached.append(False)
        return label

    end = "step_limit"
    for step in range(scene.settings.step_limit + 1):
        label = record_view()
        if label == "stop":
            stop_xy, stop_yaw = scene.robot.xy.copy(), scene.robot.yaw
            for _ in range(demos.extra_stop_views):
                _jitter(scene, rng, stop_xy, stop_yaw, JITTER_M, math.radians(JITTER_DEG))
                record_view()
            scene.robot.place(stop_xy, stop_yaw)
            end = scene.pick(angles[step]).reason if reached[step] else "unreachable"
            break
        if step == scene.settings.step_limit:
            break
        executed = label
        if rng.random() < demos.noise_prob:
            executed = MOTIONS[int(rng.integers(len(MOTIONS) - 1))]
        scene.drive(executed, rng)
        if scene.collided:
            end = "collision"
            break
    n = len(labels)
    is_stop = np.array(labels) == MOTIONS.index("stop")
    return {
        "images": np.stack(images),
        "motion": np.array(labels, np.int8),
        "episode": np.full(n, index, np.int32),
        "step": np.arange(n, dtype=np.int16),
        "distance": np.full(n, distance, np.float32),
        "object": np.full(n, scene.settings.objects.index(drawn["object"]), np.int8),
        "is_stop": is_stop,
        "pick_angles": np.stack(angles),
        "pick_grasp": np.stack(grasps),
        # The expert's grasps of an episode are trusted as picking targets when its own pick succeeded and
        # IK reached each of them (the extra views' grasps are not executed, only solved).
        "pick_success": is_stop & (end == "success") & np.array(reached),
        "_end": end,
    }


def _work(job) -> dict:
    demos, seed, index = job
    return record_episode(_scene, demos, seed, index)


def record(settings: WorldSettings, demos, seed: int, out_dir) -> dict:
    """Record demos.episodes episodes into shards in out_dir (atomically); returns the stage's metrics."""
    start = time.perf_counter()
    jobs = [(demos, seed, i) for i in range(demos.episodes)]
    ends: dict[str, int] = {}
    label_counts = np.zeros(len(MOTIONS), int)
    samples = picks = 0
    with store.atomic_dir(out_dir) as tmp, WorkerPool(_init_worker, (settings,), f"demos {TASK}") as pool:
        writer = store.ShardWriter(tmp, {"task": TASK, "motions": list(MOTIONS)})
        buffer: list[dict] = []

        def flush():
            if buffer:
                writer.write({k: np.concatenate([b[k] for b in buffer]) for k in buffer[0] if not k.startswith("_")})
                buffer.clear()

        for episode in Progress(pool.map(_work, jobs), total=len(jobs), desc="demos guide_pick", unit="episode"):
            ends[episode["_end"]] = ends.get(episode["_end"], 0) + 1
            label_counts += np.bincount(episode["motion"], minlength=len(MOTIONS))
            samples += len(episode["motion"])
            picks += int(episode["is_stop"].sum())
            buffer.append(episode)
            if sum(len(b["motion"]) for b in buffer) >= demos.shard_size:
                flush()
        flush()
        writer.close()
    return {
        "episodes": demos.episodes,
        "samples": samples,
        "pick_samples": picks,
        "expert_success_rate": ends.get("success", 0) / demos.episodes,
        "episode_ends": dict(sorted(ends.items())),
        "motion_counts": {m: int(c) for m, c in zip(MOTIONS, label_counts)},
        "seconds": time.perf_counter() - start,
    }


def stage_sections(task: str) -> list[str]:
    """The params sections demos@<task> reads."""
    return ["seed", "guide_pick", "demos"]


def stage(task: str, params) -> dict:
    """demos@<task>: the expert's episodes into data/demos/<task>/; returns the stage's metrics."""
    world = world_settings(params.guide_pick)
    metrics = record(world, params.demos.guide_pick, params.seed, f"data/demos/{task}")
    return metrics | {"renderer": render.description(world.camera.renderer)}
