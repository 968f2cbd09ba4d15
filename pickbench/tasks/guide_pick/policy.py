"""The learned guide_pick policy: stereo images in, a motion or a grasp's joint angles out.

It sees only the two images (through the frozen trunk); the calibrated camera geometry and the arm's
kinematic model are the robot's own knowledge, as on any calibrated robot.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from pickbench.core import seeding
from pickbench.sim import xarm
from pickbench.sim.camera import StereoCamera
from pickbench.tasks.guide_pick.heads import GuidePickNet, ProjectionPickHead, SharedPart
from pickbench.tasks.guide_pick.mobile import MOTIONS, REACH_X, REACH_Y, tuck_angles

CELL_HEIGHT = 0.03  # m: the height at which cell centres are projected (typical object centre)
HEIGHT_SCALE = 10.0  # fingertip height is learned in decimetres, near the scale of the other outputs
PICK_HEADS = ("paper", "projection")


def floor_grid(camera: StereoCamera, cell: float):
    """Cell centres (xs ahead, ys to the left, m) over the arm's reach, and where they project in each image,
    for grid_sample."""
    xs = np.arange(REACH_X[0], REACH_X[1] + 1e-9, cell)
    ys = np.arange(-REACH_Y, REACH_Y + 1e-9, cell)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.stack([gx, gy, np.full_like(gx, CELL_HEIGHT)], -1).reshape(-1, 3)
    grids = []
    for pinhole in (camera.left, camera.right):
        pixels = pinhole.project(points, (0.0, 0.0, 0.0), 0.0)
        grids.append(torch.from_numpy(2.0 * pixels / pinhole.size - 1.0).float().reshape(len(xs), len(ys), 2))
    return xs, ys, grids[0], grids[1]


def bin_yaw(index, bins: int):
    """A (fractional) bin -> its yaw, folded into [-pi/2, pi/2)."""
    yaw = -math.pi / 2 + (np.asarray(index) + 0.5) * math.pi / bins
    return (yaw + math.pi / 2) % math.pi - math.pi / 2


def yaw_soft_target(yaw: np.ndarray, bins: int) -> np.ndarray:
    """(n, bins): a Gaussian of one bin around each yaw, on the circle of half a turn (the last bin neighbours
    the first), so that a near miss costs less than a far one."""
    position = (np.asarray(yaw) + math.pi / 2) / (math.pi / bins) - 0.5
    distance = np.abs(np.arange(bins)[None, :] - position[:, None])
    distance = np.minimum(distance, bins - distance)
    weights = np.exp(-0.5 * distance ** 2)
    return weights / weights.sum(1, keepdims=True)


def decode_yaw(logits: torch.Tensor, bins: int) -> float:
    """The argmax bin refined by a softmax-weighted mean over it and its two circular neighbours."""
    best = int(logits.argmax())
    around = torch.tensor([(best - 1) % bins, best, (best + 1) % bins])
    weights = torch.softmax(logits[around], 0).numpy()
    return float(bin_yaw(best + float(weights @ np.array([-1.0, 0.0, 1.0])), bins))


def decode_projection(cell_logits: torch.Tensor, attributes: torch.Tensor, xs, ys, yaw_bins: int) -> np.ndarray:
    """(n, rows, cols) logits and (n, bins + 1, rows, cols) attributes -> (n, 4) grasps (x, y, z, yaw).

    The position is the argmax cell refined by a softmax-weighted mean over its 3 x 3 neighbours; yaw and
    height are read at the argmax cell. z is link 7's height (fingertips plus their depth).
    """
    n, rows, cols = cell_logits.shape
    flat = cell_logits.reshape(n, -1).argmax(dim=1)
    out = np.zeros((n, 4))
    for k in range(n):
        i, j = divmod(int(flat[k]), cols)
        i0, i1, j0, j1 = max(i - 1, 0), min(i + 2, rows), max(j - 1, 0), min(j + 2, cols)
        weights = torch.softmax(cell_logits[k, i0:i1, j0:j1].reshape(-1), 0).reshape(i1 - i0, j1 - j0).numpy()
        out[k, 0] = float((weights.sum(1) * xs[i0:i1]).sum())
        out[k, 1] = float((weights.sum(0) * ys[j0:j1]).sum())
        out[k, 2] = float(attributes[k, -1, i, j]) / HEIGHT_SCALE + xarm.FINGERTIP_DEPTH
        out[k, 3] = decode_yaw(attributes[k, :yaw_bins, i, j], yaw_bins)
    return out


def denormalise(targets: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Eq. 2: a = a_norm (A_max - A_min) + A_min; column 0 is the gripper, 1-6 the joints."""
    return targets * (high - low) + low


def projection_head(checkpoint: dict) -> ProjectionPickHead:
    """A checkpoint's trained projection picking head, at the width it was trained with; its grids are loaded
    with its weights."""
    c = checkpoint
    blank = torch.zeros(len(c["cells_x"]), len(c["cells_y"]), 2)
    with seeding.torch_init(0):  # the initial weights are replaced by the checkpoint's; never a global draw
        head = ProjectionPickHead(c["channels"] // 2, blank, blank, c["yaw_bins"], c["projection_width"])
    head.load_state_dict(c["projection"])
    return head.eval()


class GuidePickPolicy:
    def __init__(self, checkpoint: dict, kinematics: xarm.Kinematics):
        c = checkpoint
        self.checkpoint = c
        self.kinematics = kinematics
        self.tuck = tuck_angles(kinematics)
        with seeding.torch_init(0):  # the initial weights are replaced by the checkpoint's; never a global draw
            self.net = GuidePickNet(c["channels"], tuple(c["pooled_size"]))
        self.net.load_state_dict(c["guide_net"])
        self.net.eval()
        self.projection = projection_head(c)
        self.low, self.high = np.asarray(c["range_low"]), np.asarray(c["range_high"])
        self.cells_x, self.cells_y = np.asarray(c["cells_x"]), np.asarray(c["cells_y"])

    @torch.no_grad()
    def motion(self, maps: torch.Tensor) -> str:
        return MOTIONS[int(self.net.motion_logits(SharedPart.pool(maps)).argmax(dim=1)[0])]

    @torch.no_grad()
    def grasp_angles(self, maps: torch.Tensor, head: str) -> tuple[np.ndarray, bool]:
        """Six arm joint angles of the grasp from one head, and whether IK reached the head's grasp (the
        paper's head gives joint angles directly: always True)."""
        if head == "paper":
            normalised = self.net.pick_targets(SharedPart.pool(maps)).numpy()
            return denormalise(normalised, self.low, self.high)[0, 1:], True
        logits, attributes = self.projection(maps)
        grasp = decode_projection(logits, attributes, self.cells_x, self.cells_y, self.checkpoint["yaw_bins"])[0]
        result = self.kinematics.inverse(grasp[:3], xarm.top_down(grasp[3]), seed=self.tuck)
        return result.angles, result.ok
