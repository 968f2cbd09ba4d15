"""Closed-loop guide_pick trials: the policy sees only the stereo pair; physics judges the pick.

Trials run in a pool of worker processes, each with its own scene, trunk and the policies of every training seed.
Each trial draws from its own generator (seeded by evaluate.seed, its index and the training seed whose policy
drives it: the same trials for every backbone) and every worker runs its trunk on one thread, so results
do not depend on the order or the number of processes. At the stop pose the first picking head picks in the
driven scene and every other head on the trial rebuilt for it (the same draws, the same motions, checked to
reach the same stop pose), so the heads are compared on identical trials.
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from pickbench.core import seeding, stats, strips
from pickbench.core.machine import resolve_device
from pickbench.core.pool import WorkerPool
from pickbench.core.progress import Progress
from pickbench.core.schema import Features
from pickbench.sim import render, xarm
from pickbench.tasks.guide_pick.mobile import ARM_MOUNT
from pickbench.tasks.guide_pick.policy import PICK_HEADS, GuidePickPolicy
from pickbench.tasks.guide_pick.world import GuidePickScene, WorldSettings, world_settings
from pickbench.vision.backbones import Trunk, features_trunk, trunk_recipe
from pickbench.vision.features import PairEncoder

STAGE, TASK = "evaluate", "guide_pick"


@dataclass(frozen=True)
class PolicySpec:
    """Everything a worker needs to build the policies: the trunk the features stage used (its params), the
    channel statistics stored beside the features, and the trained checkpoint of each training seed."""

    backbone: str
    weights: str
    features: Features  # params.yaml's `features` section
    seed: int
    stats: np.ndarray
    checkpoints: dict[int, dict]
    trunk_seed: int = 0  # backbones.<name>.trunk_seed

    def trunk(self) -> Trunk:
        # One stereo pair per step: batches of 2, so a compiled trunk is compiled for that size.
        return features_trunk(self.backbone, self.weights, self.features, self.seed, batch=2,
                              trunk_seed=self.trunk_seed)

    def build(self) -> tuple[PairEncoder, dict[int, GuidePickPolicy]]:
        kinematics = xarm.Kinematics(ARM_MOUNT)  # the arm's IK, shared: it keeps no state between calls
        return (PairEncoder(self.trunk(), self.stats, batch_size=2),
                {run: GuidePickPolicy(checkpoint, kinematics) for run, checkpoint in self.checkpoints.items()})

    def prepare(self, image_size: int) -> None:
        """Build the workers' compiled trunk library here, at their one thread, before they start (each finds it
        in the cache folder and loads it in milliseconds; without this every worker would build the same one at
        once). Where the cache has it already, this only loads it; an eager trunk has none (answered before the
        trunk's model is built)."""
        if not trunk_recipe(self.backbone, self.features.precision, self.features.trunk_batch,
                            self.features.compile, resolve_device(self.features.device))[1]:
            return
        trunk = self.trunk()
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            trunk.library(trunk.preprocess(np.zeros((2, image_size, image_size, 3), np.uint8)))
        finally:
            torch.set_num_threads(threads)


_worker: dict = {}


def _init_worker(world: WorldSettings, spec: PolicySpec, seed: int, bearing_deg: float, heads) -> None:
    # One thread per worker whatever their number: the trunk's arithmetic, and so every decision, is the same
    # with 1 or 8 workers.
    torch.set_num_threads(1)
    encoder, policies = spec.build()
    _worker.update(scene=GuidePickScene(world), encoder=encoder, policies=policies, seed=seed,
                   bearing_deg=bearing_deg, heads=heads)


def _trial_job(job: tuple[int, int, float], record: bool = False) -> dict:
    """(training seed, trial index, distance) -> the trial's row, driven by that seed's policy."""
    run, index, distance = job
    w = _worker
    rng = seeding.rng(w["seed"], STAGE, TASK, index, run)
    return {"seed": run, "trial": index, **run_trial(w["scene"], w["policies"][run], w["encoder"], rng, distance,
                                                     w["bearing_deg"], w["heads"], record)}


def _recorded_trial_job(job: tuple[int, int, float]) -> dict:
    return _trial_job(job, record=True)


def run_trial(scene: GuidePickScene, policy: GuidePickPolicy, encoder: PairEncoder, rng, distance: float,
              bearing_deg: float, heads: tuple[str, ...], record: bool = False) -> dict:
    """One trial from `distance`; returns the drawn set-up, the steps and each head's outcome ('success' or a
    failure reason: collision, lost_view, step_limit, stopped_out_of_reach, unreachable, self_collision, missed,
    dropped, through_floor). With `record`, also the stereo pairs the policy saw and the motion it chose after
    each ("frames", "actions")."""
    start = copy.deepcopy(rng)  # the trial's generator before its first draw: to rebuild the stop pose
    drawn = scene.reset(rng, distance, bearing_deg)
    steps = 0
    frames, actions, driven = [], [], []

    def end(outcomes: dict) -> dict:
        return {**drawn, "steps": steps, "outcomes": outcomes, **({"frames": frames, "actions": actions} if record else {})}

    while True:
        pair = scene.observe()
        maps = encoder(pair[None])
        motion = policy.motion(maps)
        if record:
            frames.append(pair)
            actions.append(motion)
        if motion == "stop":
            break
        if steps >= scene.settings.step_limit:
            reason = "step_limit" if scene.object_in_view() else "lost_view"
            return end({h: reason for h in heads})
        scene.drive(motion, rng)
        driven.append(motion)
        steps += 1
        if scene.collided:
            return end({h: "collision" for h in heads})
    if not scene.object_in_reach():
        return end({h: "stopped_out_of_reach" for h in heads})
    outcomes = {}
    stop_pose = scene.pose()
    for k, head in enumerate(heads):
        if k:
            rebuild(scene, copy.deepcopy(start), distance, bearing_deg, driven, stop_pose)
        angles, reached = policy.grasp_angles(maps, head)
        outcomes[head] = scene.pick(angles).reason if reached else "unreachable"
    return end(outcomes)


def rebuild(scene: GuidePickScene, rng, distance: float, bearing_deg: float, motions: list[str], stop_pose) -> None:
    """The trial again up to its stop pose, for the next picking head: the same draws and the same motions,
    in physics but without rendering (the motions are those the policy chose the first time), so the arm is
    loaded without its visual shapes (no bit of the physics changes: tests/test_sim.py).

    Rebuilt, not restored: pybullet's restoreState does not bring back all the solver carries from step to
    step, so a pick after a restore ends differently from the same pick in the driven scene, and differently
    again after another head's pick. Driving the same motions from the same draws ends bit-identically.
    """
    scene.reset(rng, distance, bearing_deg, visuals=False)
    for motion in motions:
        scene.drive(motion, rng)
    if not all(np.array_equal(a, b) for a, b in zip(scene.pose(), stop_pose)):
        raise RuntimeError(f"the trial did not reach the same stop pose again after {len(motions)} motions: the "
                           f"simulation is not deterministic here")


def distance_key(distance: float) -> str:
    """The metrics' key of an initial distance: "0.5", "1.0", "0.75"."""
    return repr(float(distance))


def _summary(rows: list[dict], head: str, seed: int) -> dict:
    """stats.summary of one head's trials over the training seeds, by initial distance and by object."""
    out = stats.summary([r["outcomes"][head] for r in rows], [r["seed"] for r in rows],
                        seeding.rng(seed, "bootstrap", f"{TASK}-{head}"), by_distance=[r["distance"] for r in rows],
                        by_object=[r["object"] for r in rows])
    return out | {"by_distance": {distance_key(d): v for d, v in out["by_distance"].items()}}


def evaluate(world: WorldSettings, spec: PolicySpec, settings, seed: int,
             primary: str) -> tuple[dict, list[dict], dict]:
    """All trials (for every training seed, settings.trials_per_distance at each of settings.distances) in worker
    processes; returns (metrics, per-trial rows, the observation strips of a success and a failure)."""
    start = time.perf_counter()
    heads = (primary,) + tuple(h for h in PICK_HEADS if h != primary)
    distances = [d for d in settings.distances for _ in range(settings.trials_per_distance)]
    jobs = [(run, i, d) for run in spec.checkpoints for i, d in enumerate(distances)]
    spec.prepare(world.camera.size)
    with WorkerPool(_init_worker, (world, spec, seed, settings.bearing_deg, heads), f"evaluate {TASK}") as workers:
        rows = list(Progress(workers.map(_trial_job, jobs), total=len(jobs), desc="evaluate guide_pick", unit="trial"))
        # The longest success and the longest failure of the primary head again, recording what the policy saw:
        # a trial is a function of its seed, so the replay must end as the trial did.
        picked = strips.pick([r["outcomes"][primary] for r in rows], [r["steps"] for r in rows])
        replays = list(workers.map(_recorded_trial_job, [jobs[i] for i in picked.values()]))
    for (kind, i), replay in zip(picked.items(), replays):
        if (replay["outcomes"], replay["steps"]) != (rows[i]["outcomes"], rows[i]["steps"]):
            raise RuntimeError(f"trial {i} replayed differently ({replay['outcomes']} after {replay['steps']} steps, "
                               f"first {rows[i]['outcomes']} after {rows[i]['steps']}): the simulation is not "
                               f"deterministic here")
    observed = {kind: strips.Strip(i, replay["outcomes"][primary], np.stack(replay["frames"]), replay["actions"])
                for (kind, i), replay in zip(picked.items(), replays)}
    by_pick_head = {h: _summary(rows, h, seed) for h in heads}
    metrics = {**by_pick_head[primary], "pick_head": primary,
               "drift_scale": settings.drift_scale,
               "by_pick_head": by_pick_head,
               "steps_mean": sum(r["steps"] for r in rows) / len(rows), "seconds": time.perf_counter() - start}
    table = [{"seed": r["seed"], "trial": r["trial"], "distance": r["distance"], "object": r["object"],
              "bearing_deg": round(r["bearing_deg"], 3), "steps": r["steps"],
              **{f"outcome_{h}": r["outcomes"][h] for h in heads}} for r in rows]
    return metrics, table, observed


def stage_sections(task: str) -> list[str]:
    """The params sections evaluate@<task>-<backbone> reads."""
    return ["seed", "guide_pick", "features", "evaluate", "backbones"]


def stage(task: str, backbone: str, params, checkpoints: dict[int, dict], trunk: Trunk,
          stats) -> tuple[dict, list, dict, str]:
    """evaluate@<task>-<backbone>: each training seed's closed-loop trials, each worker building the trunk from
    the same params at batch 2; (metrics, per-trial rows, observation strips, a summary by distance)."""
    trunk_settings = params.backbones[backbone]
    # The workers' trunks on the device this process resolved: a worker that cannot see it (a Ray actor gets no
    # GPU unless it asks for one) stops with resolve_device's message rather than run on another device.
    features = replace(params.features, device=trunk.device)
    spec = PolicySpec(backbone, trunk_settings.weights, features, params.seed, stats, checkpoints,
                      trunk_settings.trunk_seed)
    settings = params.evaluate.guide_pick
    world = world_settings(params.guide_pick, settings.drift_scale)
    primary = next(iter(checkpoints.values()))["primary"]
    metrics, rows, observed = evaluate(world, spec, settings, params.evaluate.seed, primary)
    metrics["renderer"] = render.description(world.camera.renderer)
    by = ", ".join(f"{d} m {v['success_rate']:.0%}" for d, v in metrics["by_distance"].items())
    return metrics, rows, observed, by
