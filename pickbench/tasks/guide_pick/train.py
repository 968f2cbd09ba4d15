"""guide_pick by imitation of the scripted experts, on cached stereo features.

Order, as the paper: the guiding head (cross-entropy) trains the shared part and its FC layers; the paper's
picking head (sigmoid, MSE on eq. 1's targets) then trains its FC layers only, the shared part frozen. The
projection picking head trains on the raw stereo maps of the stop poses. Held-out episodes (never samples of
a training episode) give early stopping and the test metrics.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from pickbench.core import catalogue, seeding, store
from pickbench.core.errors import DataError
from pickbench.core.machine import resolve_device, resolve_precision
from pickbench.core.pool import WorkerPool
from pickbench.core.training import check_made_from, fit
from pickbench.sim import experts, xarm
from pickbench.tasks.guide_pick.heads import GuidePickNet, ProjectionPickHead, SharedPart
from pickbench.tasks.guide_pick.mobile import ARM_MOUNT, MOTIONS
from pickbench.tasks.guide_pick.policy import (HEIGHT_SCALE, GuidePickPolicy, decode_projection, denormalise,
                                               floor_grid, yaw_soft_target)
from pickbench.tasks.guide_pick.world import world_settings

STAGE, TASK = "train", "guide_pick"
POOL_CHUNK = 64  # samples pooled at a time


@dataclass
class Data:
    pooled: torch.Tensor  # (n, 2C, h/2, w/2) float16: the max-pooled stereo maps of every sample
    motion: torch.Tensor  # (n,) the expert's motion
    episode: np.ndarray  # (n,)
    stop_maps: torch.Tensor  # (s, 2C, h, w) float16: raw maps of the stop poses whose expert pick succeeded
    stop_episode: np.ndarray
    angles: np.ndarray  # (s, 6) the expert's joint angles
    grasp: np.ndarray  # (s, 4) the expert's grasp: link 7 x, y, z and yaw in the robot frame
    symmetry: np.ndarray  # (s,) the object's grasp symmetry (rad), for the yaw error

    def to(self, device: str) -> "Data":
        """The tensors on `device` (the same tensors where they are there already)."""
        return replace(self, pooled=self.pooled.to(device), motion=self.motion.to(device),
                       stop_maps=self.stop_maps.to(device))


def pooled_float(maps: torch.Tensor) -> torch.Tensor:
    """SharedPart.pool of float16 maps, in float32, a chunk at a time: float32 copies of whole shards of
    2048-channel maps were the training stage's peak memory."""
    return torch.cat([SharedPart.pool(maps[i:i + POOL_CHUNK].float()) for i in range(0, len(maps), POOL_CHUNK)])


def load(demos_dir: Path, features_dir: Path, object_names: tuple[str, ...]) -> Data:
    """Labels from the demo shards and maps from the feature shards, one shard at a time (bounded memory): the
    pooled maps of every sample and the raw maps of the stop samples are copied into tensors allocated once."""
    demos = store.read_manifest(demos_dir)
    feats = store.read_manifest(features_dir)
    check_made_from(feats, demos, features_dir, demos_dir)
    keys = ["motion", "episode", "object", "is_stop", "pick_success", "pick_angles", "pick_grasp"]
    labels = [store.read_shard(demos_dir, entry, keys) for entry in demos["shards"]]
    keeps = [label["is_stop"] & label["pick_success"] for label in labels]
    pooled = stop_maps = None
    at = stop_at = 0
    for keep, entry in zip(keeps, feats["shards"]):
        maps = torch.from_numpy(store.read_shard(features_dir, entry, ["features"])["features"])
        part = pooled_float(maps).half()  # exact: max-pooling picks one of the float16 values
        if pooled is None:
            pooled = torch.empty((feats["samples"], *part.shape[1:]), dtype=torch.float16)
            stop_maps = torch.empty((int(sum(k.sum() for k in keeps)), *maps.shape[1:]), dtype=torch.float16)
        pooled[at:at + len(part)] = part
        kept = maps[torch.from_numpy(keep)]
        stop_maps[stop_at:stop_at + len(kept)] = kept
        at, stop_at = at + len(part), stop_at + len(kept)
        del maps, part, kept  # before the next shard is read
    labels = [{k: v[keep] if k.startswith("pick") or k == "object" else v for k, v in label.items()} | {"keep": keep}
              for label, keep in zip(labels, keeps)]
    cat = {k: np.concatenate([lab[k] for lab in labels]) for k in labels[0]}
    symmetry = np.array([catalogue.kind(object_names[i]).symmetry for i in cat["object"]])
    return Data(pooled, torch.from_numpy(cat["motion"].astype(np.int64)), cat["episode"], stop_maps,
                cat["episode"][cat["keep"]], cat["pick_angles"].astype(np.float64),
                cat["pick_grasp"].astype(np.float64), symmetry)


def split_episodes(episodes: np.ndarray, test_fraction: float, val_fraction: float, seed: int):
    """(test, validation) episodes: seeded draws of those fractions of the episodes (at least one each)."""
    unique = np.unique(episodes)
    order = seeding.rng(seed, STAGE, TASK, 0).permutation(unique)
    n_test = max(1, int(round(test_fraction * len(unique))))
    n_val = max(1, int(round(val_fraction * len(unique))))
    return np.sort(order[:n_test]), np.sort(order[n_test:n_test + n_val])


def joint_ranges(angles: np.ndarray, mode: str, kinematics: xarm.Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1's A_min, A_max for (gripper, joint 1..6). 'train': the training targets' range with a 10 % margin
    (three xArm joints span 4 pi, so their limits make 0.01 worth 7 degrees); 'limits': the joint limits."""
    if mode == "limits":
        low, high = kinematics.lower, kinematics.upper
    else:
        low, high = angles.min(0), angles.max(0)
        margin = np.maximum(0.1 * (high - low), math.radians(2.0))
        low, high = low - margin, high + margin
    return np.r_[xarm.GRIPPER_OPEN, low], np.r_[xarm.GRIPPER_CLOSED, high]


def _pick_errors(angles_pred: np.ndarray, angles_true: np.ndarray, kinematics: xarm.Kinematics) -> dict:
    """Joint error (degrees) and where link 7 lands against the expert's grasp (cm)."""
    joint = np.degrees(np.abs(experts.fold(angles_pred - angles_true, 2 * math.pi)))
    position = [np.linalg.norm(kinematics.forward(p)[0] - kinematics.forward(t)[0])
                for p, t in zip(angles_pred, angles_true)]
    return {"joint_mae_deg": float(joint.mean()), "position_error_cm": float(100 * np.mean(position)),
            "position_error_cm_median": float(100 * np.median(position))}


@dataclass
class Split:
    """Sample indices of the training, validation and test episodes: all samples (guiding) and the stop-pose
    samples with a successful pick (picking)."""
    train: torch.Tensor
    val: torch.Tensor
    test: torch.Tensor
    stop_train: torch.Tensor
    stop_val: torch.Tensor
    stop_test: torch.Tensor
    stop_part: np.ndarray  # each stop-pose sample's part: 0 training, 1 validation, 2 test


def split(data: Data, settings, seed: int) -> Split:
    """Episodes split three ways: training, validation (early stopping) and test (the offline metrics)."""
    test_episodes, val_episodes = split_episodes(data.episode, settings.test_fraction, settings.val_fraction, seed)
    part = np.where(np.isin(data.episode, test_episodes), 2, np.where(np.isin(data.episode, val_episodes), 1, 0))
    stop_part = np.where(np.isin(data.stop_episode, test_episodes), 2,
                         np.where(np.isin(data.stop_episode, val_episodes), 1, 0))
    if any(not (p == k).any() for p in (part, stop_part) for k in (0, 1, 2)):
        raise DataError(f"{len(np.unique(data.episode))} episodes with {len(data.angles)} successful picks "
                        f"cannot be split into training, validation and test parts; record more episodes")

    def indices(which, k):
        return torch.from_numpy(np.flatnonzero(which == k))

    return Split(*(indices(part, k) for k in (0, 1, 2)), *(indices(stop_part, k) for k in (0, 1, 2)), stop_part)


def train_guide(net: GuidePickNet, data: Data, parts: Split, settings, generator,
                common: dict) -> tuple[dict, float, np.ndarray]:
    """The guiding head and the shared part, by cross-entropy on the motions; (run, test accuracy, confusion)."""
    x = data.pooled

    def guide_loss(idx):
        return F.cross_entropy(net.motion_logits(x[idx].float()), data.motion[idx])

    def guide_held_out():
        return guide_loss(parts.val)

    run = fit(net, list(net.shared.parameters()) + list(net.guide.parameters()),
              lambda b: guide_loss(parts.train[b]), guide_held_out, len(parts.train),
              epochs=settings.guide_epochs, desc="train guiding head", generator=generator, **common)
    with torch.no_grad():
        predicted = net.motion_logits(x[parts.test].float()).argmax(1)
    accuracy = float((predicted == data.motion[parts.test]).float().mean())
    confusion = np.zeros((len(MOTIONS), len(MOTIONS)), int)
    np.add.at(confusion, (data.motion[parts.test].cpu().numpy(), predicted.cpu().numpy()), 1)
    return run, accuracy, confusion


def train_paper_pick(net: GuidePickNet, data: Data, parts: Split, settings, kinematics, generator,
                     common: dict) -> tuple[dict, float, np.ndarray, np.ndarray, torch.Tensor]:
    """The paper's picking head: FC layers only, the shared part frozen (as trained for guiding), sigmoid and MSE
    on eq. 1's scaled angles; (run, test MSE, A_min, A_max, the pooled stop-pose maps)."""
    low, high = joint_ranges(data.angles[parts.stop_part == 0], settings.target_range, kinematics)
    full = np.c_[np.full(len(data.angles), xarm.GRIPPER_CLOSED), data.angles]
    targets = torch.from_numpy((full - low) / (high - low)).float().to(data.pooled.device)
    stop_pooled = pooled_float(data.stop_maps)
    with torch.no_grad():
        shared = net.shared(stop_pooled)

    def paper_loss(idx):
        return F.mse_loss(torch.sigmoid(net.pick(shared[idx])), targets[idx])

    run = fit(net, net.pick.parameters(), lambda b: paper_loss(parts.stop_train[b]),
              lambda: paper_loss(parts.stop_val), len(parts.stop_train), epochs=settings.pick_epochs,
              desc="train picking head (paper)", generator=generator, **common)
    with torch.no_grad():
        mse = float(paper_loss(parts.stop_test))
    return run, mse, low, high, stop_pooled


def train_projection_pick(data: Data, parts: Split, channels: int, camera, settings, seed: int, run: int,
                          generator, common: dict) -> tuple[ProjectionPickHead, dict, np.ndarray, np.ndarray, str]:
    """The projection picking head on the raw maps: a soft target over the floor grid around the true grasp, its
    yaw and height at the true cell; (head, run, grid x, grid y, precision)."""
    xs, ys, grid_left, grid_right = floor_grid(camera, settings.grid_cell)
    with seeding.torch_init(seeding.torch_seed(seed, STAGE, TASK, 3, run)):
        head = ProjectionPickHead(channels // 2, grid_left, grid_right, settings.yaw_bins, settings.width)
    cell_i = np.clip(np.rint((data.grasp[:, 0] - xs[0]) / settings.grid_cell), 0, len(xs) - 1).astype(int)
    cell_j = np.clip(np.rint((data.grasp[:, 1] - ys[0]) / settings.grid_cell), 0, len(ys) - 1).astype(int)
    # A soft target around the true grasp (sd one cell), so that near misses cost less than far ones.
    d2 = ((xs[None, :, None] - data.grasp[:, 0, None, None]) ** 2
          + (ys[None, None, :] - data.grasp[:, 1, None, None]) ** 2)
    soft = np.exp(-d2 / (2 * settings.grid_cell ** 2))
    device = data.stop_maps.device
    head.to(device)
    soft = torch.from_numpy(soft / soft.sum((1, 2), keepdims=True)).float().to(device)
    yaw_target = torch.from_numpy(yaw_soft_target(data.grasp[:, 3], settings.yaw_bins)).float().to(device)
    height_target = torch.from_numpy((data.grasp[:, 2] - xarm.FINGERTIP_DEPTH) * HEIGHT_SCALE).float().to(device)
    ci, cj = torch.from_numpy(cell_i).to(device), torch.from_numpy(cell_j).to(device)
    # The head's convolutions are most of the stage's time: where the CPU has native bf16 its forward runs under
    # bf16 autocast (settings.precision auto), with float32 weights, optimiser and loss; its decisions (the test
    # metrics, the evaluation) are taken in float32.
    precision = resolve_precision(settings.precision, device.type)

    def projection_loss(idx):
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
            logits, attributes = head(data.stop_maps[idx].float())
        logits, attributes = logits.float(), attributes.float()
        position = -(soft[idx] * torch.log_softmax(logits.reshape(len(idx), -1), 1).reshape_as(logits)).sum((1, 2))
        at = attributes[torch.arange(len(idx), device=device), :, ci[idx], cj[idx]]
        yaw = -(yaw_target[idx] * torch.log_softmax(at[:, : settings.yaw_bins], 1)).sum(1)
        height = (at[:, -1] - height_target[idx]) ** 2
        return (position + yaw + height).mean()

    run = fit(head, head.parameters(), lambda b: projection_loss(parts.stop_train[b]),
              lambda: projection_loss(parts.stop_val), len(parts.stop_train), epochs=settings.pick_epochs,
              desc="train picking head (projection)", generator=generator, **common)
    return head, run, xs, ys, precision


def pick_errors_on_test(checkpoint: dict, net: GuidePickNet, head: ProjectionPickHead, data: Data, parts: Split,
               stop_pooled: torch.Tensor, settings, kinematics) -> dict:
    """Both picking heads' joint errors on the test episodes' stop poses (the projection head's grasps through
    IK, as the policy does), and the projection head's yaw error."""
    low, high = np.asarray(checkpoint["range_low"]), np.asarray(checkpoint["range_high"])
    xs, ys = np.asarray(checkpoint["cells_x"]), np.asarray(checkpoint["cells_y"])
    policy = GuidePickPolicy(checkpoint, kinematics)
    truth = data.angles[parts.stop_test.numpy()]
    with torch.no_grad():  # net and head are back on the CPU: their inputs too
        paper_angles = denormalise(net.pick_targets(stop_pooled[parts.stop_test].cpu()).numpy(), low, high)[:, 1:]
        logits, attributes = head(data.stop_maps[parts.stop_test].cpu().float())
    grasps = decode_projection(logits, attributes, xs, ys, settings.yaw_bins)
    projection_angles = np.array([kinematics.inverse(g[:3], xarm.top_down(g[3]), seed=policy.tuck).angles
                                  for g in grasps])
    by_head = {"paper": _pick_errors(paper_angles, truth, kinematics),
               "projection": _pick_errors(projection_angles, truth, kinematics)}
    # Yaw error up to the object's symmetry (a cube's grasp is the same turned by 90 degrees, a cylinder's by any).
    test = parts.stop_part == 2
    raw = grasps[:, 3] - data.grasp[test, 3]
    yaw_error = np.abs([experts.fold(float(r), float(s)) for r, s in zip(raw, data.symmetry[test])])
    by_head["projection"]["yaw_error_deg"] = float(np.degrees(yaw_error).mean())
    return by_head


def train(data: Data, parts: Split, settings, camera, seed: int, run: int, meta: dict) -> tuple[dict, dict]:
    """Train the guiding head and both picking heads of training seed `run`, in that order from one generator
    (its initialisation and data order are the seed's own; the episodes' split is every seed's); returns
    (checkpoint, metrics)."""
    start = time.perf_counter()
    channels, pooled_size = data.pooled.shape[1], tuple(data.pooled.shape[2:])
    kinematics = xarm.Kinematics(ARM_MOUNT)
    common = dict(batch_size=settings.batch_size, lr=settings.lr, weight_decay=settings.weight_decay,
                  patience=settings.patience)
    generator = seeding.torch_generator(seed, STAGE, TASK, 1, run)
    with seeding.torch_init(seeding.torch_seed(seed, STAGE, TASK, 2, run)):
        net = GuidePickNet(channels, pooled_size).to(data.pooled.device)
        guide_run, guide_accuracy, confusion = train_guide(net, data, parts, settings, generator, common)
        paper_run, pick_mse, low, high, stop_pooled = train_paper_pick(net, data, parts, settings, kinematics,
                                                                       generator, common)
        head, projection_run, xs, ys, precision = train_projection_pick(data, parts, channels, camera, settings,
                                                                         seed, run, generator, common)
    net.cpu()  # a checkpoint holds CPU tensors, whatever trained them
    head.cpu()
    checkpoint = {
        **meta, "channels": int(channels), "pooled_size": list(pooled_size), "primary": settings.pick_head,
        "guide_net": net.state_dict(), "projection": head.state_dict(), "range_low": low.tolist(),
        "range_high": high.tolist(), "cells_x": xs.tolist(), "cells_y": ys.tolist(), "yaw_bins": settings.yaw_bins,
        "projection_width": settings.width,
    }
    by_head = pick_errors_on_test(checkpoint, net, head, data, parts, stop_pooled, settings, kinematics)
    kinematics.close()
    metrics = {
        "guide_accuracy": guide_accuracy,
        "pick_joint_mae_deg": by_head[settings.pick_head]["joint_mae_deg"],
        "pick_mse": pick_mse,
        "epoch_seconds": guide_run["epoch_seconds"],
        "pick_head": settings.pick_head,
        "projection_precision": precision,
        "device": data.pooled.device.type,
        "by_pick_head": by_head,
        "guide_confusion": {"labels": list(MOTIONS), "matrix": confusion.tolist()},
        "samples": {"train": len(parts.train), "validation": len(parts.val), "test": len(parts.test),
                    "pick_train": len(parts.stop_train), "pick_validation": len(parts.stop_val),
                    "pick_test": len(parts.stop_test)},
        "epochs": {"guide": guide_run["epochs"], "pick_paper": paper_run["epochs"],
                   "pick_projection": projection_run["epochs"]},
        "history": {"guide": guide_run["history"], "pick_paper": paper_run["history"],
                    "pick_projection": projection_run["history"]},
        "seconds": time.perf_counter() - start,
    }
    return checkpoint, metrics


def stage_sections(task: str) -> list[str]:
    """The params sections train@<task>-<backbone> reads."""
    return ["seed", "guide_pick", "train"]


_worker: dict = {}


def _init_worker(demos_dir: Path, features_dir: Path, object_names, settings, camera, seed: int, meta: dict,
                 device: str) -> None:
    # One thread per worker, so that a seed's arithmetic, and so its heads, do not depend on the machine's core
    # count (torch's default thread count) or on the number of workers. Nothing is read here: the worker's first
    # job reads the data (_data), so that a missing or damaged file reaches the stage as that job's error.
    torch.set_num_threads(1)
    _worker.update(args=(demos_dir, features_dir, object_names), settings=settings, camera=camera, seed=seed,
                   meta=meta, device=device)


def _data() -> tuple[Data, Split]:
    """The worker's data and its split, read once per worker."""
    if "data" not in _worker:
        data = load(*_worker["args"]).to(_worker["device"])
        _worker["data"] = data, split(data, _worker["settings"], _worker["seed"])
    return _worker["data"]


def _train_seed(run: int) -> tuple[int, dict, dict]:
    """Every head of training seed `run`, in a worker process: (run, checkpoint, metrics)."""
    data, parts = _data()
    w = _worker
    return run, *train(data, parts, w["settings"], w["camera"], w["seed"], run, w["meta"])


def stage(task: str, features_dir: str, meta: dict, params) -> tuple[dict, dict, dict, str]:
    """train@<task>-<backbone>: the heads of every training seed on the same features and split, each seed in a
    worker process; ({seed: checkpoint}, {seed: metrics}, {seed: learning curves by head}, a one-line summary)."""
    s, seeds = params.train.guide_pick, params.train.seeds
    args = (Path(f"data/demos/{task}"), Path(features_dir), params.guide_pick.objects, s,
            world_settings(params.guide_pick).camera, params.seed, meta, resolve_device(params.train.device))
    checkpoints, metrics, curves = {}, {}, {}
    with WorkerPool(_init_worker, args, f"train {TASK}", most=len(seeds)) as workers:
        for run, checkpoint, m in workers.map(_train_seed, seeds):
            checkpoints[run], metrics[run] = checkpoint, m
            curves[run] = m.pop("history")
    summary = ", ".join(f"seed {run}: guiding {m['guide_accuracy']:.1%}, picking ({m['pick_head']}) "
                        f"{m['pick_joint_mae_deg']:.2f} deg" for run, m in metrics.items())
    return checkpoints, metrics, curves, summary
