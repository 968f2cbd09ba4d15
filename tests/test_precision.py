"""Precision must not change results: the trained heads decide the same on bf16 and on fp32 features.

The tiny copy's heads were trained on the features stage's features; here the same trunk runs its demo images
once in bf16 (autocast, as the pipeline runs it where the CPU has native bf16) and once in fp32, and the
guiding head's motion must agree on at least AGREEMENT of them. (cobot_grasp's chosen grasp agreed within 2 cm
on 21 of the tiny run's 24 scenes, under that bar: the check for it is still to come.)
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pickbench import config, store
from pickbench.backbones import REGISTRY, Trunk
from pickbench.features import PairEncoder, load_stats
from pickbench.heads import SharedPart
from pickbench.policy import GuidePickPolicy
from pickbench.sim import xarm
from pickbench.sim.mobile import ARM_MOUNT

AGREEMENT = 0.9  # the stated tolerance: bf16 rounding may flip a decision between near-equal scores
BACKBONE = "resnet50"  # the deepest trunk of the matrix: the most rounding on the way


def _maps(repo, task: str) -> dict[str, torch.Tensor]:
    params = config.load(["seed", "features", "backbones"], repo / "params.yaml", backbones=(BACKBONE,))
    f = params.features
    stats = load_stats(repo / "data" / "features" / task / BACKBONE, REGISTRY[BACKBONE].channels[f.layer])
    pairs = store.read_all(repo / "data" / "demos" / task, ["images"])["images"][:48]
    return {precision: PairEncoder(Trunk(BACKBONE, params.backbones[BACKBONE].weights, f.layer, precision,
                                         params.seed), stats, f.batch_size)(pairs) for precision in ("bf16", "fp32")}


@torch.no_grad()
def test_the_guiding_head_chooses_the_same_motions_on_bf16_and_fp32_features(reproduced):
    maps = _maps(reproduced, "guide_pick")
    kinematics = xarm.Kinematics(ARM_MOUNT)
    policy = GuidePickPolicy(store.load_torch(reproduced / "data" / "models" / "guide_pick" / f"{BACKBONE}.pt"),
                             kinematics)
    kinematics.close()
    motions = {p: policy.net.motion_logits(SharedPart.pool(m)).argmax(dim=1).numpy() for p, m in maps.items()}
    assert not torch.equal(maps["bf16"], maps["fp32"])  # the two precisions really differ
    assert np.mean(motions["bf16"] == motions["fp32"]) >= AGREEMENT
