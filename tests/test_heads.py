"""The heads learn what they should on toy problems where the answer is known."""
from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pickbench.core.errors import TrainingError
from pickbench.core.training import fit
from pickbench.tasks.guide_pick.heads import GuidePickNet, ProjectionPickHead
from pickbench.tasks.guide_pick.policy import decode_projection, floor_grid


def _fit(model, params, loss, held_out, n, epochs=30):
    return fit(model, params, loss, held_out, n, epochs=epochs, patience=epochs, batch_size=32, lr=3e-3,
               weight_decay=0.0, generator=torch.Generator().manual_seed(0), desc="toy")


def test_guiding_head_learns_a_separable_toy_set():
    g = torch.Generator().manual_seed(0)
    n, channels = 400, 16
    labels = torch.randint(0, 7, (n,), generator=g)
    x = 0.1 * torch.randn(n, channels, 7, 7, generator=g)
    x[torch.arange(n), labels, 3, 3] += 3.0  # the class is which channel lights up
    torch.manual_seed(0)
    net = GuidePickNet(channels, (7, 7))
    train, test = torch.arange(300), torch.arange(300, 400)
    _fit(net, net.parameters(), lambda b: F.cross_entropy(net.motion_logits(x[train[b]]), labels[train[b]]),
         lambda: F.cross_entropy(net.motion_logits(x[test]), labels[test]), len(train))
    accuracy = (net.motion_logits(x[test]).argmax(1) == labels[test]).float().mean()
    assert accuracy > 0.9
    # The untrained head is at chance: the check above can fail.
    assert (GuidePickNet(channels, (7, 7)).motion_logits(x[test]).argmax(1) == labels[test]).float().mean() < 0.5


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_projection_head_finds_an_object_seen_by_both_cameras(world, precision):
    """Maps with a blob where a random floor cell projects into each camera: the head must point to that cell,
    trained in float32 or under bf16 autocast, as tasks/guide_pick/train.py trains it where the CPU has native bf16
    (its decisions taken in float32)."""
    cell = 0.03
    xs, ys, grid_left, grid_right = floor_grid(world.camera, cell)
    g = torch.Generator().manual_seed(0)
    n, channels, size = 240, 4, 14
    i = torch.randint(4, len(xs) - 1, (n,), generator=g)
    j = torch.randint(1, len(ys) - 1, (n,), generator=g)
    maps = 0.05 * torch.randn(n, 2 * channels, size, size, generator=g)
    for k in range(n):
        for side, grid in ((0, grid_left), (1, grid_right)):
            u, v = ((grid[i[k], j[k]] + 1) / 2 * size).long().clamp(0, size - 1)
            maps[k, side * channels, v, u] += 3.0
    torch.manual_seed(0)
    head = ProjectionPickHead(channels, grid_left, grid_right, yaw_bins=4, width=16)
    target = i * len(ys) + j

    def loss(idx):
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
            logits, _ = head(maps[idx])
        return F.cross_entropy(logits.float().reshape(len(idx), -1), target[idx])

    train, test = torch.arange(200), torch.arange(200, 240)
    _fit(head, head.parameters(), lambda b: loss(train[b]), lambda: loss(test), len(train), epochs=40)
    with torch.no_grad():
        logits, attributes = head(maps[test])
    grasps = decode_projection(logits, attributes, xs, ys, 4)
    error = np.hypot(grasps[:, 0] - xs[i[test]], grasps[:, 1] - ys[j[test]])
    assert np.mean(error < 2 * cell) > 0.8


def test_a_nan_loss_stops_training_with_a_message():
    model = torch.nn.Linear(2, 1)
    with pytest.raises(TrainingError, match="loss became nan.*lr"):
        _fit(model, model.parameters(), lambda b: model(torch.full((len(b), 2), float("nan"))).mean(),
             lambda: 0.0, 8, epochs=1)


def test_a_nan_held_out_loss_stops_training_with_a_message():
    model = torch.nn.Linear(2, 1)
    with pytest.raises(TrainingError, match="held-out loss became nan.*lr"):
        _fit(model, model.parameters(), lambda b: model(torch.ones(len(b), 2)).pow(2).mean(),
             lambda: float("nan"), 8, epochs=3)


def test_projection_head_survives_a_checkpoint_round_trip(world, tmp_path):
    """Saved in a checkpoint and loaded as the policy loads it (policy.projection_head), a head of a width other
    than the default gives the same scores (each grid keeps its own values)."""
    from pickbench.core import store
    from pickbench.tasks.guide_pick.policy import projection_head

    xs, ys, grid_left, grid_right = floor_grid(world.camera, 0.03)
    torch.manual_seed(0)
    head = ProjectionPickHead(4, grid_left, grid_right, yaw_bins=4, width=8)
    store.save_torch(tmp_path / "seed0.pt", {"channels": 8, "cells_x": xs.tolist(), "cells_y": ys.tolist(),
                                             "yaw_bins": 4, "projection_width": 8, "projection": head.state_dict()})
    loaded = projection_head(store.load_torch(tmp_path / "seed0.pt"))
    assert not torch.equal(loaded.grid_left, loaded.grid_right) and not loaded.training
    maps = torch.randn(3, 8, 14, 14)
    with torch.no_grad():
        assert torch.allclose(head(maps)[0], loaded(maps)[0])


@pytest.mark.parametrize("degrees", [-89.0, -40.0, 0.0, 7.0, 33.0, 88.0])
def test_yaw_targets_decode_back_to_their_yaw_across_the_wrap(degrees):
    import math

    from pickbench.tasks.guide_pick.policy import decode_yaw, yaw_soft_target

    yaw = math.radians(degrees)
    target = torch.from_numpy(yaw_soft_target(np.array([yaw]), 12)[0])
    decoded = decode_yaw(torch.log(target), 12)
    error = (decoded - yaw + math.pi / 2) % math.pi - math.pi / 2
    assert abs(math.degrees(error)) < 4.0  # a bin is 15 degrees: its centre alone could be 7.5 off
