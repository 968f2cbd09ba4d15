"""cobot_grasp evaluation: fresh scenes, the frozen policy, every grasp executed in physics.

Three passes, so that the trunk runs batched while physics runs in worker processes:
1. the workers render each scene (for every training seed, the seen set, the unseen set, then the wide set) from
   its own seed;
2. the trunk and every head of the scene's training seed choose their actions from the RGB and depth images alone;
3. the workers rebuild each scene from the same seed for every head's grasp (cobot_scenes.grasp_job), so
   the heads are compared on identical trials.
"""
from __future__ import annotations

import time
from collections import Counter, defaultdict

import numpy as np
import torch

from pickbench.core import seeding, stats, strips
from pickbench.core.progress import Progress
from pickbench.core.schema import COBOT_OBJECT_SETS
from pickbench.sim import render
from pickbench.tasks.cobot_grasp.demos import TASK, grasp_job, pool, render_job
from pickbench.tasks.cobot_grasp.policy import choose, heads_from_checkpoint
from pickbench.tasks.cobot_grasp.world import CobotWorld, task_world
from pickbench.vision.features import PairEncoder

STAGE = "evaluate"


def scene_jobs(world: CobotWorld, settings, seed: int, runs: tuple[int, ...]) -> tuple[list[tuple], list[str]]:
    """The evaluation's scenes, as render and grasp jobs, and the object set of each: for each training seed in
    `runs`, settings.<set>_episodes scenes of each of COBOT_OBJECT_SETS in turn, drawn from streams of that seed's own
    (the same for every backbone). Each set's scenes are seeded apart from the others', so that changing how many
    scenes of one set run leaves every scene of the others as it was."""
    jobs, sets = [], []
    for run in runs:
        for name in COBOT_OBJECT_SETS:
            stage = STAGE if name == "seen" else f"{STAGE}-{name}"
            count = getattr(settings, f"{name}_episodes")
            jobs += [(seed, stage, i, getattr(world, name), run) for i in range(count)]
            sets += [name] * count
    return jobs, sets


def evaluate(world: CobotWorld, encoder: PairEncoder, heads: dict[int, dict], checkpoints: dict[int, dict],
             settings, seed: int, primary: str) -> tuple[dict, list[dict], dict]:
    """For every training seed s, the scenes of scene_jobs; every head in heads[s] ({variant: QMapHead}, primary
    first) grasps each of them. Returns (metrics, per-episode rows, the observation strips of the primary head's
    first success and first failure)."""
    start = time.perf_counter()
    runs = tuple(heads)
    jobs, sets = scene_jobs(world, settings, seed, runs)
    variants = list(heads[runs[0]])
    with pool(world, "evaluate cobot_grasp") as workers:
        scenes = list(Progress(workers.map(render_job, jobs), total=len(jobs), desc="evaluate cobot_grasp: render",
                               unit="scene"))
        t0 = time.perf_counter()
        images = np.stack([s["images"] for s in scenes])
        maps = torch.cat([encoder(images[i:i + encoder.batch_size])
                          for i in range(0, len(images), encoder.batch_size)])
        actions = {v: [None] * len(jobs) for v in variants}
        for run in runs:  # each seed's heads choose on that seed's scenes
            mine = [k for k, job in enumerate(jobs) if job[4] == run]
            xs, ys = np.asarray(checkpoints[run]["cells_x"]), np.asarray(checkpoints[run]["cells_y"])
            with torch.no_grad():
                for v, head in heads[run].items():
                    chosen = choose(head(maps[mine]), xs, ys, np.asarray(checkpoints[run]["yaws"][v]))
                    for k, action in zip(mine, chosen):
                        actions[v][k] = action
        policy_seconds = time.perf_counter() - t0
        grasp_jobs = [(job, [actions[v][k] for v in variants]) for k, job in enumerate(jobs)]
        results = list(Progress(workers.map(grasp_job, grasp_jobs), total=len(jobs),
                                desc="evaluate cobot_grasp: grasp", unit="scene"))
    rows, outcomes, targets = [], {v: [] for v in variants}, {v: [] for v in variants}
    episode = dict.fromkeys(runs, 0)
    for k, ((centres, result), scene) in enumerate(zip(results, scenes)):
        rendered = scene["centres"][: int(scene["count"])]
        if not np.array_equal(centres.astype(np.float32), rendered):
            raise RuntimeError(f"scene {k} was not rebuilt identically for its grasps: the simulation is not "
                               f"deterministic here")
        run = jobs[k][4]
        object_set = getattr(world, sets[k])
        row = {"seed": run, "episode": episode[run], "object_set": sets[k], "objects": int(scene["count"])}
        episode[run] += 1
        for v, outcome in zip(variants, result):
            reason = outcome.reason
            x, y, yaw = actions[v][k]
            # The object nearest the grasp: the one the head went for (for the by-object table).
            near = int(np.argmin(np.hypot(rendered[:, 0] - x, rendered[:, 1] - y)))
            outcomes[v].append(reason)
            targets[v].append(object_set[int(scene["objects"][near])])
            row |= {f"{v}_x": round(float(x), 4), f"{v}_y": round(float(y), 4),
                    f"{v}_yaw_deg": round(float(np.degrees(yaw)), 1), f"{v}_object": targets[v][-1],
                    f"{v}_outcome": reason}
        rows.append(row)
    seeds_of = [job[4] for job in jobs]
    by_head = {v: stats.summary(outcomes[v], seeds_of, seeding.rng(seed, "bootstrap", f"{TASK}-{v}"),
                                by_object_set=sets, by_object=targets[v]) for v in variants}
    observed = {}
    for kind, k in strips.pick(outcomes[primary]).items():
        x, y, yaw = actions[primary][k]
        observed[kind] = strips.Strip(k, outcomes[primary][k], scenes[k]["images"][None],
                                      [f"grasp at ({x:.3f}, {y:.3f}) m, wrist {np.degrees(yaw):.0f} deg"],
                                      world.table_pixels(np.array([[x, y]])))
    seconds = time.perf_counter() - start
    failures_by_object = defaultdict(Counter)  # the primary head's, for the report's per-object table
    for name, reason in zip(targets[primary], outcomes[primary]):
        if reason != "success":
            failures_by_object[name][reason] += 1
    metrics = {**by_head[primary], "head": primary, "by_head": by_head,
               "object_sets": {name: list(getattr(world, name)) for name in COBOT_OBJECT_SETS},
               "failures_by_object": {name: dict(sorted(f.items())) for name, f in sorted(failures_by_object.items())},
               "policy_seconds_per_scene": policy_seconds / len(jobs), "seconds": seconds,
               "episodes_per_second": len(jobs) / seconds}
    return metrics, rows, observed


def stage_sections(task: str) -> list[str]:
    """The params sections evaluate@<task>-<backbone> reads, how the cobot grasps (cobot_grasp_physics) among them."""
    return ["seed", task, "cobot_grasp_physics", "features", "evaluate", "backbones"]


def stage(task: str, backbone: str, params, checkpoints: dict[int, dict], trunk,
          stats) -> tuple[dict, list, dict, str]:
    """evaluate@<task>-<backbone>: each training seed's heads grasp that seed's scenes, the primary first;
    (metrics, per-scene rows, observation strips, a summary by object set)."""
    world = task_world(params, task, params.cobot_grasp_physics)
    encoder = PairEncoder(trunk, stats, batch_size=params.features.batch_size)
    primary = next(iter(checkpoints.values()))["primary"]
    heads = {}
    for run, checkpoint in checkpoints.items():
        trained = heads_from_checkpoint(checkpoint, world)
        heads[run] = {primary: trained[primary]} | {v: h for v, h in trained.items() if v != primary}
    metrics, rows, observed = evaluate(world, encoder, heads, checkpoints, params.evaluate.cobot_grasp,
                                       params.evaluate.seed, primary)
    metrics["renderer"] = render.description(world.camera.renderer)
    by = ", ".join(f"{s} {v['success_rate']:.0%}" for s, v in metrics["by_object_set"].items())
    return metrics, rows, observed, by
