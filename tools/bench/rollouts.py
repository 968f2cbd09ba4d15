"""Rendering and rollouts: the cameras, the evaluate pools, closed-loop steps and bf16 against fp32 decisions."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from pickbench.core import schema, seeding, store
from pickbench.core.pool import WorkerPool
from pickbench.vision.backbones import REGISTRY, features_trunk, params_trunk
from tools.bench import (CYCLE, MODELS, POOL_BACKBONE, POOL_TRIALS, POOL_WORKERS, PRECISION_PAIRS, ROLLOUT_STEPS,
                         STEREO_PAIRS)
from tools.bench.profiles import profile_guide_trial, profile_summary, scene_grasps
from tools.bench.timing import pool_speedup, rate, timed


def cobot_render(world, jobs: list, workers, repeats: int) -> dict:
    """cobot_scenes.render_job (reset the scene, settle it, render RGB + depth: 2 images) of every job in this
    process and through the pool `workers`, in interleaved rounds (see pool_speedup)."""
    from pickbench.tasks.cobot_grasp import demos as cobot_scenes

    cobot_scenes._init_worker(world)  # this process as one pool worker would be
    try:
        return {**pool_speedup(("images_per_second", 2 * len(jobs),
                                lambda: [cobot_scenes.render_job(job) for job in jobs]),
                               ("pool_images_per_second", 2 * len(jobs),
                                lambda: list(workers.map(cobot_scenes.render_job, jobs))), repeats),
                "pool_workers": POOL_WORKERS, "scenes": len(jobs)}
    finally:
        cobot_scenes._scene.close()
        cobot_scenes._scene = None
_guide_scene = None


def _init_guide_render_worker(world) -> None:
    from pickbench.tasks.guide_pick.world import GuidePickScene

    global _guide_scene
    _guide_scene = GuidePickScene(world)
    _guide_scene.reset(seeding.rng(0, "bench", "guide_pick"), 1.0, 10.0)


def _guide_render_job(_) -> None:
    for _ in range(STEREO_PAIRS):
        _guide_scene.observe()


def guide_pick_render(scene, repeats: int) -> dict:
    """The stereo pair (observe(): 2 images) in this process, STEREO_PAIRS a call, and in POOL_WORKERS
    processes at once (two jobs of STEREO_PAIRS pairs each), in interleaved rounds (see pool_speedup)."""
    jobs = list(range(2 * POOL_WORKERS))
    with WorkerPool(_init_guide_render_worker, (scene.settings,), "bench", most=POOL_WORKERS) as pool:
        return {**pool_speedup(("images_per_second", 2 * STEREO_PAIRS,
                                lambda: [scene.observe() for _ in range(STEREO_PAIRS)]),
                               ("pool_images_per_second", 2 * STEREO_PAIRS * len(jobs),
                                lambda: list(pool.map(_guide_render_job, jobs))), repeats),
                "pool_workers": POOL_WORKERS}


def guide_pick_evaluate_pool(world, params, repeats: int) -> tuple[dict, dict] | None:
    """Whole closed-loop trials (1 m) through the evaluate stage's own pool, workers and policy, with 1 and with
    POOL_WORKERS workers: trials/s and the speedup; then where a trial's time goes (the same trials profiled in
    the pool, see profile_parts). Needs the pipeline's trained POOL_BACKBONE model (None without it). Each
    pool's start-up (spawn, trunk build and its library's load) is left out by the warm-up."""
    from pickbench.tasks.guide_pick import evaluate as rollout
    from pickbench.tasks.guide_pick.policy import PICK_HEADS
    from pickbench.vision.features import load_stats

    model = Path(MODELS) / "guide_pick" / POOL_BACKBONE
    if not model.is_dir():
        return None
    seed, checkpoint = next(iter(store.load_seed_checkpoints(model).items()))  # the first training seed's heads
    f = params.features
    stats = load_stats(Path("data/features/guide_pick") / POOL_BACKBONE, REGISTRY[POOL_BACKBONE].channels[f.layer],
                       checkpoint["stats_sha256"])
    spec = rollout.PolicySpec(POOL_BACKBONE, "auto", f, params.seed, stats, {seed: checkpoint})
    jobs = [(seed, i, 1.0) for i in range(POOL_TRIALS)]
    args = (world, spec, params.seed, 10.0, PICK_HEADS)
    spec.prepare(world.camera.size)  # as the evaluate stage does: the workers load its library
    # Both pools at once (the idle one waits on its queue), so that their rounds interleave.
    with WorkerPool(rollout._init_worker, args, "bench", most=1) as one, \
            WorkerPool(rollout._init_worker, args, "bench", most=POOL_WORKERS) as pool:
        out = pool_speedup(("trials_per_second", len(jobs), lambda: list(one.map(rollout._trial_job, jobs))),
                           ("pool_trials_per_second", len(jobs), lambda: list(pool.map(rollout._trial_job, jobs))),
                           repeats)
        profile = profile_summary(list(pool.map(profile_guide_trial, jobs)),
                                  f"a trial from 1 m ({POOL_BACKBONE}, every picking head)", "trials")
    return {"backbone": POOL_BACKBONE, "trials": POOL_TRIALS, **out, "pool_workers": POOL_WORKERS}, profile


def first_images(demos: Path, count: int) -> np.ndarray:
    """The first `count` image pairs of a demos folder (fewer where it holds fewer), over as many shards as that
    takes."""
    manifest, parts, total = store.read_manifest(demos), [], 0
    for entry in manifest["shards"]:
        if total >= count:
            break
        parts.append(store.read_shard(demos, entry, ["images"])["images"])
        total += len(parts[-1])
    return np.concatenate(parts)[:count]


def precision_agreement(name: str, params, pairs: int = PRECISION_PAIRS, root: Path = Path(".")) -> dict | None:
    """Do bf16 features change the trained heads' decisions? The first `pairs` demo pairs of each task (in the
    checkout at `root`) through the pipeline's own trunk (params_trunk: the params' backbone and `features`, so at the
    paper profile compiled with frozen weights, kept on disk) in bf16 and in fp32, then the pipeline's trained
    heads: guide_pick's motion (argmax), cobot_grasp's chosen grasp (same wrist angle and within eq. 3's 2 cm
    radius, where a grasp earns its reward) and greedy cell; and how far apart the two precisions' features are
    (mean absolute difference, in the standardised features' units of one spread); per task, the pairs used
    (`<task>_pairs`) and how many different decisions fp32 made on them (`<task>_fp32_distinct`: motions,
    greedy cells), since agreement on a head that always decides the same says little; so also
    `<task>_output_shift`, which means something whatever the decisions: the heads' outputs (motion logits,
    Q-maps) bf16 against fp32, mean absolute difference, in units of their mean absolute deviation over the
    pairs in fp32 (0: bf16 changes nothing; 1: bf16 moves them as far as another image does). None without
    the pipeline's models (run dvc repro first)."""
    from dataclasses import replace

    from pickbench.sim import xarm
    from pickbench.tasks.cobot_grasp import policy as cobot_policy
    from pickbench.tasks.cobot_grasp import world as cobot_grasp
    from pickbench.tasks.guide_pick.heads import SharedPart
    from pickbench.tasks.guide_pick.mobile import ARM_MOUNT
    from pickbench.tasks.guide_pick.policy import GuidePickPolicy
    from pickbench.vision.features import PairEncoder, load_stats

    models = {task: root / MODELS / task / name for task in ("guide_pick", "cobot_grasp")}
    if not all(path.is_dir() for path in models.values()):
        return None
    f = params.features
    out = {"pairs": pairs}
    for task, path in models.items():
        checkpoint = next(iter(store.load_seed_checkpoints(path).values()))  # the first training seed's heads
        stats = load_stats(root / "data" / "features" / task / name, REGISTRY[name].channels[f.layer],
                           checkpoint["stats_sha256"])
        demos = root / "data" / "demos" / task
        images = first_images(demos, pairs)
        out[f"{task}_pairs"] = len(images)
        maps = {p: PairEncoder(params_trunk(name, params, features=replace(f, precision=p)), stats,
                               f.batch_size)(images) for p in ("bf16", "fp32")}
        out[f"{task}_feature_difference"] = float((maps["bf16"] - maps["fp32"]).abs().mean())
        with torch.no_grad():
            if task == "guide_pick":
                kinematics = xarm.Kinematics(ARM_MOUNT)
                policy = GuidePickPolicy(checkpoint, kinematics)
                kinematics.close()
                logits = {p: policy.net.motion_logits(SharedPart.pool(m)) for p, m in maps.items()}
                out["guide_pick_output_shift"] = output_shift(logits)
                motion = {p: v.argmax(dim=1).numpy() for p, v in logits.items()}
                out["guide_pick_motion"] = float(np.mean(motion["bf16"] == motion["fp32"]))
                out["guide_pick_fp32_distinct"] = len(np.unique(motion["fp32"]))
            else:
                world = cobot_grasp.world_settings(params.cobot_grasp)
                head = cobot_policy.heads_from_checkpoint(checkpoint, world)[checkpoint["primary"]]
                xs, ys = np.asarray(checkpoint["cells_x"]), np.asarray(checkpoint["cells_y"])
                yaws = np.asarray(checkpoint["yaws"][checkpoint["primary"]])
                q = {p: head(m) for p, m in maps.items()}
                out["cobot_grasp_output_shift"] = output_shift(q)
                cell = {p: cobot_policy.greedy(v) for p, v in q.items()}
                grasp = {p: cobot_policy.choose(v, xs, ys, yaws) for p, v in q.items()}
                near = np.hypot(*(grasp["bf16"][:, :2] - grasp["fp32"][:, :2]).T) <= schema.REWARD_RADIUS
                out["cobot_grasp_grasp"] = float(np.mean(near & (grasp["bf16"][:, 2] == grasp["fp32"][:, 2])))
                out["cobot_grasp_cell"] = float(np.mean((cell["bf16"] == cell["fp32"]).all(axis=1)))
                out["cobot_grasp_fp32_distinct"] = len({tuple(c) for c in np.asarray(cell["fp32"])})
    return out


def output_shift(outputs: dict) -> float:
    """How far bf16 moves a head's outputs ({"bf16", "fp32"}: (pairs, ...) tensors), in units of how far the
    fp32 outputs move between pairs (mean absolute deviation from their mean over the pairs)."""
    fp32 = outputs["fp32"].double()
    spread = float((fp32 - fp32.mean(dim=0)).abs().mean())
    if spread == 0:
        return float("inf")  # a head that answers every image alike: no scale to judge the shift by
    return float((outputs["bf16"].double() - fp32).abs().mean()) / spread


def guide_pick_rollout(scene, name: str, settings, seed: int, repeats: int) -> dict:
    """Closed-loop steps as the evaluate stage runs them, less the learned head: observe the stereo pair,
    encode it through PairEncoder with the trunk at batch 2 (unit statistics: mean 0, scale 1), drive one
    motion."""
    from pickbench.vision.features import PairEncoder

    # The evaluate stage's trunk for guide_pick: one stereo pair a pass (rollout.PolicySpec.build).
    trunk = features_trunk(name, "random", settings, seed, batch=2)
    unit = np.stack([np.zeros(2 * trunk.channels), np.ones(2 * trunk.channels)]).astype(np.float32)
    encoder = PairEncoder(trunk, unit, batch_size=1)
    rng = seeding.rng(seed, "bench", "guide_pick", 1)

    def run():
        for k in range(ROLLOUT_STEPS):
            encoder(scene.observe()[None])
            scene.drive(CYCLE[k % len(CYCLE)], rng)

    return rate("steps_per_second", ROLLOUT_STEPS, timed(run, repeats))


def cobot_rollout(jobs: list, workers, repeats: int) -> dict:
    """An evaluation's episodes through the pool: render_job of every scene, then grasp_job with its
    scene_grasps, one per head, each in the scene rebuilt (physics; no trunk and no head)."""
    from pickbench.tasks.cobot_grasp.demos import grasp_job, render_job

    def run():
        scenes = list(workers.map(render_job, jobs))
        list(workers.map(grasp_job, [(job, scene_grasps(s)) for job, s in zip(jobs, scenes)]))

    return {**rate("episodes_per_second", len(jobs), timed(run, repeats)), "workers": POOL_WORKERS,
            "scenes": len(jobs)}
