"""cobot_grasp's training sessions timed over a few episodes, scaled to a stage."""
from __future__ import annotations

import statistics

import numpy as np
import torch

from pickbench.core import seeding
from pickbench.core.machine import cpu_has_bf16
from pickbench.core.pool import worker_count
from tools.bench.timing import median_spread, rounds

TRAIN_EPISODES = 20  # episodes of each timed session: a cobot_grasp session's cost per episode
TRAIN_SCENES = 64  # random scenes the timed sessions draw from (the stage's ~680 cost the same per episode)


def cobot_training(world, settings, depths: dict[str, int], map_size: int, repeats: int) -> dict:
    """The cobot_grasp train stage's own loop (run_session in tasks/cobot_grasp/train.py) on random maps of the
    features' shape, one thread as in its workers: for each head variant of `settings` (train.cobot_grasp) and each map depth
    in `depths` ({backbone: channels per image}), ms an episode of session 1 and of session 2 over
    TRAIN_EPISODES each (so one held-out accuracy check every accuracy_every episodes, as in the stage, where
    that divides TRAIN_EPISODES), in fp32 and, where the CPU has native bf16, in bf16 (train.cobot_grasp.precision:
    the head's training forward under autocast), all in interleaved rounds. `stage_seconds` scales a round's
    figures to the params' episode counts and hands the variants to worker_count() workers in order as the stage
    does: a stage's sessions, without its reading the data, its reward maps and its workers' start."""
    from dataclasses import replace

    from pickbench.tasks.cobot_grasp.heads import QMapHead
    from pickbench.tasks.cobot_grasp.policy import grids_for
    from pickbench.tasks.cobot_grasp.train import run_session

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        short = replace(settings, session1_episodes=TRAIN_EPISODES, session2_episodes=TRAIN_EPISODES)
        precisions = ["fp32"] + (["bf16"] if cpu_has_bf16() else [])
        rng = np.random.default_rng(0)
        recipes = {}
        for backbone, channels in depths.items():
            maps = torch.from_numpy(rng.standard_normal((TRAIN_SCENES + 16, 2 * channels, map_size, map_size),
                                                        np.float32).astype(np.float16))
            for variant in settings.heads:
                mapping, action = variant.split("-")
                yaws = world.wrist_yaws(action)
                rewards = (rng.random((TRAIN_SCENES + 16, len(yaws), world.grid_cells, world.grid_cells)) > 0.97
                           ).astype(np.float32)
                for precision in precisions:
                    with seeding.torch_init(0):
                        head = QMapHead(channels, mapping, *grids_for(world, yaws), settings.width)
                    data = (maps[:TRAIN_SCENES], rewards[:TRAIN_SCENES], maps[TRAIN_SCENES:], rewards[TRAIN_SCENES:],
                            replace(short, precision=precision), np.random.default_rng(1), variant)
                    for session in (1, 2):
                        recipes[(backbone, variant, precision, session)] = (
                            lambda head=head, session=session, data=data: run_session(head, session, *data))
        times, _ = rounds(recipes, repeats)
    finally:
        torch.set_num_threads(threads)
    episodes = {1: settings.session1_episodes, 2: settings.session2_episodes}
    runs = []
    for backbone, channels in depths.items():
        for precision in precisions:
            def per_episode(variant, session):
                return [t / TRAIN_EPISODES for t in times[(backbone, variant, precision, session)]]

            heads = {v: {f"session{k}_ms": 1000 * statistics.median(per_episode(v, k)) for k in (1, 2)}
                     for v in settings.heads}
            stage = []
            for r in range(repeats):
                free = [0.0] * min(worker_count(), len(settings.heads))
                for v in settings.heads:  # each to the next free worker, as the train stage submits them
                    free[free.index(min(free))] += sum(episodes[k] * per_episode(v, k)[r] for k in (1, 2))
                stage.append(max(free))
            runs.append({"backbone": backbone, "channels": channels, "precision": precision, "heads": heads,
                         **median_spread("stage_seconds", stage)})
    return {"what": f"{TRAIN_EPISODES}-episode sessions on random {map_size} x {map_size} maps, one thread",
            "episodes": {f"session{k}": n for k, n in episodes.items()},
            "workers": min(worker_count(), len(settings.heads)), "runs": runs}


def training_lines(out: dict) -> list[str]:
    """cobot_grasp's training sessions (out["train"], runs since 2026-12-22), one line per precision."""
    t = out.get("train", {}).get("cobot_grasp")
    if not t:
        return []
    lines = []
    for precision in dict.fromkeys(r["precision"] for r in t["runs"]):
        runs = [r for r in t["runs"] if r["precision"] == precision]
        label = "fp32" if precision == "fp32" else f"{precision} autocast"
        lines.append(f"training: cobot_grasp in {label}, {t['what']}, scaled to {t['episodes']['session1']} + "
                     f"{t['episodes']['session2']} episodes on {t['workers']} workers: " + "; ".join(
                         f"{r['backbone']} ({r['channels']} channels) {r['stage_seconds']:.0f} s a stage ("
                         + ", ".join(f"{v} {h['session1_ms']:.0f} + {h['session2_ms']:.0f} ms"
                                     for v, h in r["heads"].items()) + " an episode)" for r in runs))
    return lines
