"""Deep Q-learning of cobot_grasp's output CNN over cached RGB-D features (paper 2, sec. 4).

An episode is one grasp attempt (paper 2): the scene's features are the state, a grid cell and wrist angle
the action, eq. 3 the reward, and the next state is terminal, so the update's gamma term multiplies zero.
Training computes eq. 3 from the cell's position and the object's stored position (the quantities eq. 3
reads), so it runs over cached features; the evaluation executes every grasp in physics.

- Session 1, from scratch: epsilon-greedy attempts, the Q update on the attempted cell,
  Q <- Q + alpha (R + gamma max Q' - Q), fitted with a Huber loss and Adam.
- Session 2, demonstration through reward shaping, starting from session 1's weights: every episode's scene
  joins a replay memory; a batch of them is fitted towards Q + alpha (R - Q) on every cell at once, R the
  reward map computed from the objects' known positions.
Accuracy is measured as the paper did: every `accuracy_every` episodes, the greedy action on
`accuracy_attempts` held-out scenes, a hit when eq. 3 rewards it.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import torch
import torch.nn.functional as F

from pickbench.core import seeding, store
from pickbench.core.errors import DataError
from pickbench.core.machine import resolve_device, resolve_precision
from pickbench.core.pool import WorkerPool, shared_queue
from pickbench.core.progress import Progress
from pickbench.core.schema import REWARD_RADIUS
from pickbench.core.training import check_made_from, step
from pickbench.tasks.cobot_grasp.heads import QMapHead
from pickbench.tasks.cobot_grasp.policy import greedy, grids_for
from pickbench.tasks.cobot_grasp.world import CobotWorld, closing_fits, task_world

TASK = "cobot_grasp"


def eq3(distance: np.ndarray) -> np.ndarray:
    """Paper 2's reward: 1 / (d + 1) within REWARD_RADIUS of the object, else 0."""
    distance = np.asarray(distance, dtype=np.float64)
    return np.where(distance <= REWARD_RADIUS, 1.0 / (distance + 1.0), 0.0)


def reward_maps(centres, narrow_yaws, symmetries, xs, ys, yaws, tolerance: float | None) -> np.ndarray:
    """(n, angles, rows, cols) eq. 3 rewards of every cell and wrist yaw for n scenes.

    d is the horizontal distance between the cell centre and the nearest object centre (the gripper goes
    top-down). With a tolerance (radians; the rotation variant) a yaw earns the reward only when the fingers
    close across that object's narrowest width; without one (the paper's fixed wrist) every yaw does.
    Padding objects (NaN centres) earn nothing.
    """
    centres = np.asarray(centres, dtype=np.float64)
    n, slots = centres.shape[:2]
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    d = np.hypot(gx[None, None] - centres[:, :, 0, None, None], gy[None, None] - centres[:, :, 1, None, None])
    per_object = np.nan_to_num(eq3(np.nan_to_num(d, nan=np.inf)))  # (n, slots, rows, cols)
    fits = np.ones((n, slots, len(yaws)), bool)
    if tolerance is not None:
        for i in range(n):
            for o in range(slots):
                if np.isfinite(narrow_yaws[i, o]):
                    fits[i, o] = closing_fits(yaws, float(narrow_yaws[i, o]), float(symmetries[i, o]), tolerance)
    return (per_object[:, :, None] * fits[:, :, :, None, None]).max(axis=1).astype(np.float32)


def epsilon(episode: int, s) -> float:
    return s.epsilon_end + (s.epsilon_start - s.epsilon_end) * math.exp(-episode / s.epsilon_decay)


def _hits(head: QMapHead, maps: torch.Tensor, rewards: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        actions = greedy(head(maps.float()).cpu())
    return rewards[np.arange(len(actions)), actions[:, 0], actions[:, 1], actions[:, 2]] > 0


def run_session(head: QMapHead, session: int, maps: torch.Tensor, rewards: np.ndarray, val_maps: torch.Tensor,
                val_rewards: np.ndarray, s, rng: np.random.Generator, desc: str,
                progress=lambda episodes: None) -> tuple[list[dict], dict]:
    """One training session (1: from scratch, 2: reward shaping); returns its curve rows and timings.
    progress(k) is called with every k episodes done. Where s.precision resolves to bf16 the head's training
    forward runs under bf16 autocast, its Q-values, loss, weights and Adam in float32; the held-out accuracy and
    the evaluation decide in float32."""
    device = maps.device.type
    bf16 = resolve_precision(s.precision, device) == "bf16"
    optimiser = torch.optim.Adam(head.parameters(), lr=s.lr, weight_decay=s.weight_decay)
    episodes = s.session1_episodes if session == 1 else s.session2_episodes
    n = len(maps)
    replay: list[int] = []
    rows_out, forward, backward, losses = [], [], [], []
    reported = 0  # episodes passed to progress()
    for episode in range(episodes):
        head.train()
        scene = int(rng.integers(n))
        t0 = time.perf_counter()
        if session == 1:
            with torch.autocast(device, dtype=torch.bfloat16, enabled=bf16):
                q = head(maps[scene:scene + 1].float())[0].reshape(-1).float()
            if rng.random() < epsilon(episode, s):
                action = int(rng.integers(q.numel()))
            else:
                action = int(q.argmax())
            reward = float(rewards[scene].reshape(-1)[action])
            # Terminal next state (one grasp per episode): R + gamma * 0.
            target = q[action].detach() + s.alpha * (reward + s.gamma * 0.0 - q[action].detach())
            loss = F.huber_loss(q[action], target)
        else:
            replay.append(scene)
            batch = rng.choice(np.array(replay), size=s.batch_size)
            with torch.autocast(device, dtype=torch.bfloat16, enabled=bf16):
                q = head(maps[batch].float()).float()
            shaped = torch.from_numpy(rewards[batch]).to(device)
            target = q.detach() + s.alpha * (shaped - q.detach())
            weight = 1.0 + (s.positive_weight - 1.0) * (shaped > 0).float()
            loss = (weight * F.huber_loss(q, target, reduction="none")).mean()
        t1 = time.perf_counter()
        losses.append(step(optimiser, loss, f"{desc}: session {session}, episode {episode + 1}",
                           "train.cobot_grasp.lr", s.lr))
        forward.append(t1 - t0)
        backward.append(time.perf_counter() - t1)
        if (episode + 1) % s.accuracy_every == 0 or episode + 1 == episodes:
            head.eval()
            pick = rng.choice(len(val_maps), size=min(s.accuracy_attempts, len(val_maps)), replace=False)
            accuracy = float(_hits(head, val_maps[pick], val_rewards[pick]).mean())
            rows_out.append({"session": session, "episode": episode + 1, "loss": float(np.mean(losses[-s.accuracy_every:])),
                             "accuracy": accuracy, "epsilon": epsilon(episode, s)})
            progress(episode + 1 - reported)
            reported = episode + 1
    head.eval()
    return rows_out, {"forward_seconds": float(np.median(forward)), "backward_seconds": float(np.median(backward)),
                      "final_loss": float(np.mean(losses[-s.accuracy_every:]))}


def split(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Scene indices for training and for the held-out accuracy, fixed by the seed."""
    order = seeding.rng(seed, "train", TASK, 0).permutation(n)
    n_val = max(1, int(round(val_fraction * n)))
    if n - n_val < 1:
        raise DataError(f"{n} demo scenes leave none for training after holding out {n_val}; "
                        f"raise demos.cobot_grasp.episodes")
    return np.sort(order[n_val:]), np.sort(order[:n_val])


_worker: dict = {}


def _init_worker(demos_dir, features_dir, world: CobotWorld, s, seed: int, device: str, progress) -> None:
    # One thread per worker whatever their number, so that every head's arithmetic, and so its weights, are
    # the same with 1 or 3 workers. Nothing is read here: the data is read by the worker's first job (_data), so
    # that a missing or damaged file reaches the stage as that job's error, not as a worker that failed to start.
    torch.set_num_threads(1)
    _worker.update(args=(demos_dir, features_dir), world=world, s=s, seed=seed, device=device, progress=progress)


def _data() -> dict:
    """The worker's training and held-out maps and the demos' object geometry, read once per worker; the
    whole feature set is dropped once split, so a worker holds one copy of it."""
    if "data" not in _worker:
        demos_dir, features_dir = _worker["args"]
        demos = store.read_all(demos_dir, ["centres", "narrow_yaws", "symmetries"])
        maps = torch.from_numpy(store.read_all(features_dir, ["features"])["features"]).to(_worker["device"])
        train_idx, val_idx = split(len(maps), _worker["s"].val_fraction, _worker["seed"])
        _worker["data"] = {"demos": demos, "train_idx": train_idx, "val_idx": val_idx, "channels": maps.shape[1] // 2,
                           "train_maps": maps[train_idx], "val_maps": maps[val_idx]}
    return _worker["data"]


def _train_variant(job: tuple[str, int]) -> dict:
    """Sessions 1 and 2 of one head variant (mapping-action) for one training seed, from the draws of its own
    generators, in a worker process."""
    variant, run = job
    d, world, s, seed = _data(), _worker["world"], _worker["s"], _worker["seed"]
    xs, ys = world.cells()
    mapping, action = variant.split("-")
    yaws = world.wrist_yaws(action)
    tolerance = math.radians(world.angle_tolerance_deg) if action == "rotation" else None
    demos = d["demos"]
    rewards = reward_maps(demos["centres"], demos["narrow_yaws"], demos["symmetries"], xs, ys, yaws, tolerance)
    train_rewards, val_rewards = rewards[d["train_idx"]], rewards[d["val_idx"]]
    with seeding.torch_init(seeding.torch_seed(seed, "train", f"{TASK}-{variant}", 0, run)):
        head = QMapHead(d["channels"], mapping, *grids_for(world, yaws), s.width).to(_worker["device"])
    rng = seeding.rng(seed, "train", f"{TASK}-{variant}", 0, run)
    t0 = time.perf_counter()
    data = (d["train_maps"], train_rewards, d["val_maps"], val_rewards, s, rng, variant, _worker["progress"].put)
    rows1, timing1 = run_session(head, 1, *data)
    rows2, timing2 = run_session(head, 2, *data)
    metrics = {
        "train_success_rate": float(_hits(head, d["val_maps"], val_rewards).mean()),
        "session1_accuracy": rows1[-1]["accuracy"], "session1_final_loss": timing1["final_loss"],
        "final_loss": timing2["final_loss"], "forward_seconds": timing2["forward_seconds"],
        "backward_seconds": timing2["backward_seconds"], "seconds": time.perf_counter() - t0,
    }
    head.cpu()  # a checkpoint holds CPU tensors, whatever trained it
    return {"variant": variant, "run": run, "state": head.state_dict(), "metrics": metrics, "curve": rows1 + rows2,
            "yaws": yaws.tolist(), "channels": d["channels"], "train_scenes": len(d["train_idx"]),
            "val_scenes": len(d["val_idx"])}


def _follow(progress, bar: Progress) -> None:
    """Move the bar by each count of episodes the queue brings, until it brings None."""
    for episodes in iter(progress.get, None):
        bar.update(episodes)


def train(demos_dir, features_dir, world: CobotWorld, s, seed: int, seeds: tuple[int, ...], meta: dict,
          device: str) -> tuple[dict, dict]:
    """Sessions 1 and 2 for every head variant of s.heads (mapping-action) and every training seed, each in a
    worker process (they share nothing but the data); returns ({seed: checkpoint}, {seed: metrics})."""
    check_made_from(store.read_manifest(features_dir), store.read_manifest(demos_dir), features_dir, demos_dir)
    primary = f"{s.mapping}-{s.action}"
    jobs = [(head, run) for run in seeds for head in s.heads]
    progress = shared_queue()  # episodes done, from every worker: one bar over all heads
    # The jobs in order, each to the next free worker: a seed's primary (rotation: 4 wrist angles) is its longest.
    with WorkerPool(_init_worker, (demos_dir, features_dir, world, s, seed, device, progress), f"train {TASK}",
                    most=len(jobs)) as workers, \
            Progress(total=len(jobs) * (s.session1_episodes + s.session2_episodes), desc=f"train {TASK}",
                     unit="episode") as bar:
        # The bar follows the queue in a thread of its own, so that it moves whether the variants train in worker
        # processes or, in a pool of one, here as they are submitted (pickbench/core/pool.py's InProcess).
        follower = threading.Thread(target=_follow, args=(progress, bar), daemon=True)
        follower.start()
        done = {(r["variant"], r["run"]): r for r in workers.map(_train_variant, jobs)}  # a worker's error too
        progress.put(None)
        follower.join()
        bar.update(bar.total - bar.n)
    xs, ys = world.cells()
    checkpoints, metrics = {}, {}
    for run in seeds:
        trained = {v: done[(v, run)] for v in s.heads}
        p = trained[primary]["metrics"]
        metrics[run] = {
            "episodes": s.session1_episodes + s.session2_episodes,
            "final_loss": p["final_loss"], "train_success_rate": p["train_success_rate"],
            "forward_seconds": p["forward_seconds"], "backward_seconds": p["backward_seconds"],
            "head": primary, "precision": resolve_precision(s.precision, device), "device": device,
            "by_head": {v: trained[v]["metrics"] for v in s.heads},
            "train_scenes": trained[primary]["train_scenes"], "val_scenes": trained[primary]["val_scenes"],
            "seconds": sum(trained[v]["metrics"]["seconds"] for v in s.heads),
            "curves": {v: trained[v]["curve"] for v in s.heads},
        }
        checkpoints[run] = {**meta, "primary": primary, "channels": trained[primary]["channels"], "width": s.width,
                            "heads": {v: trained[v]["state"] for v in s.heads}, "cells_x": xs.tolist(),
                            "cells_y": ys.tolist(), "yaws": {v: trained[v]["yaws"] for v in s.heads}}
    return checkpoints, metrics


def stage_sections(task: str) -> list[str]:
    """The params sections train@<task>-<backbone> reads."""
    return ["seed", task, "train"]


def stage(task: str, features_dir: str, meta: dict, params) -> tuple[dict, dict, dict, str]:
    """train@<task>-<backbone>: ({seed: checkpoint}, {seed: metrics}, {seed: learning curves by head}, a
    one-line summary)."""
    checkpoints, metrics = train(f"data/demos/{task}", features_dir, task_world(params, task),
                                 params.train.cobot_grasp, params.seed, params.train.seeds, meta,
                                 resolve_device(params.train.device))
    curves = {run: m.pop("curves") for run, m in metrics.items()}
    summary = ", ".join(f"seed {run}: {m['head']} greedy hit rate on held-out scenes {m['train_success_rate']:.1%}"
                        for run, m in metrics.items())
    return checkpoints, metrics, curves, summary
