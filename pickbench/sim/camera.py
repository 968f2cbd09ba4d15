"""A stereo pair of pinhole cameras fixed to a robot's frame, rendered with pybullet's TinyRenderer or its EGL
plugin (render.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pickbench.sim import render

NEAR, FAR = 0.02, 6.0


@dataclass(frozen=True)
class Pinhole:
    """One camera: eye in the robot's frame, looking along the robot's x axis, pitched down; `renderer`, which of
    render.RENDERERS its client draws with."""

    eye: tuple[float, float, float]
    pitch_deg: float
    fov_deg: float
    size: int
    renderer: str = "tiny"

    def view(self, base_position, base_yaw: float) -> np.ndarray:
        """The 4x4 world-to-camera (OpenGL) matrix for the robot at a planar pose."""
        c, s = math.cos(base_yaw), math.sin(base_yaw)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        eye = np.asarray(base_position, dtype=float) + rot @ np.asarray(self.eye)
        pitch = math.radians(self.pitch_deg)
        forward = rot @ np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
        up = rot @ np.array([math.sin(pitch), 0.0, math.cos(pitch)])
        flat = p.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())
        return np.array(flat).reshape(4, 4, order="F")

    def projection(self) -> np.ndarray:
        flat = p.computeProjectionMatrixFOV(self.fov_deg, 1.0, NEAR, FAR)
        return np.array(flat).reshape(4, 4, order="F")

    def project(self, points, base_position, base_yaw: float) -> np.ndarray:
        """Pixel coordinates (column, row; may lie outside the image) of world points, shape (n, 2).

        Points behind the camera get NaN.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        homogeneous = np.c_[points, np.ones(len(points))]
        clip = (self.projection() @ self.view(base_position, base_yaw) @ homogeneous.T).T
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[:, :2] / clip[:, 3:4]
        pixels = np.c_[(ndc[:, 0] + 1) / 2 * self.size, (1 - ndc[:, 1]) / 2 * self.size]
        pixels[clip[:, 3] <= 0] = np.nan
        return pixels

    def _image_call(self, client: int, base_position, base_yaw: float) -> dict:
        """getCameraImage's arguments for this camera's image from a robot pose."""
        return {"width": self.size, "height": self.size,
                "viewMatrix": self.view(base_position, base_yaw).flatten(order="F").tolist(),
                "projectionMatrix": self.projection().flatten(order="F").tolist(),
                "renderer": render.flag(client, self.renderer), "physicsClientId": client}

    def segmentation(self, client: int, base_position, base_yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """The body unique id and the link index seen at each pixel (-1 for a body's base), int (size, size)
        each; -1 and -1 where no body shows."""
        mask = p.getCameraImage(**self._image_call(client, base_position, base_yaw),
                                flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX)[4]
        mask = np.asarray(mask).reshape(self.size, self.size)
        # pybullet packs a pixel's body and link into one int: body + ((link + 1) << 24).
        return np.where(mask >= 0, mask & ((1 << 24) - 1), -1), np.where(mask >= 0, (mask >> 24) - 1, -1)

    def render(self, client: int, base_position, base_yaw: float) -> np.ndarray:
        """An RGB image, uint8 (size, size, 3)."""
        return self.render_rgbd(client, base_position, base_yaw)[0]

    def render_rgbd(self, client: int, base_position, base_yaw: float,
                    light: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """An RGB image, uint8 (size, size, 3), and the depth along the optical axis in metres, float32
        (size, size), from the same pose and field of view (one render call). `light`: TinyRenderer's light
        keywords (appearance.light; the EGL renderer draws only their direction, so schema refuses the two
        together); none keeps the renderer's default light."""
        _, _, rgba, buffer, _ = p.getCameraImage(**self._image_call(client, base_position, base_yaw),
                                                 flags=p.ER_NO_SEGMENTATION_MASK, **(light or {}))
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.size, self.size, 4)[:, :, :3]
        # The depth buffer is OpenGL's non-linear z in [0, 1]; this turns it into metres.
        z = np.asarray(buffer, dtype=np.float64).reshape(self.size, self.size)
        depth = FAR * NEAR / (FAR - (FAR - NEAR) * z)
        return rgb, depth.astype(np.float32)


@dataclass(frozen=True)
class StereoCamera:
    """Two pinholes a baseline apart along the robot's y axis (left at +y), like the paper's ZED."""

    centre: tuple[float, float, float]
    baseline: float
    pitch_deg: float
    fov_deg: float
    size: int
    renderer: str = "tiny"

    @property
    def left(self) -> Pinhole:
        x, y, z = self.centre
        return Pinhole((x, y + self.baseline / 2, z), self.pitch_deg, self.fov_deg, self.size, self.renderer)

    @property
    def right(self) -> Pinhole:
        x, y, z = self.centre
        return Pinhole((x, y - self.baseline / 2, z), self.pitch_deg, self.fov_deg, self.size, self.renderer)

    def render(self, client: int, base_position, base_yaw: float) -> np.ndarray:
        """The stereo pair, uint8 (2, size, size, 3): left then right."""
        return np.stack([self.left.render(client, base_position, base_yaw),
                         self.right.render(client, base_position, base_yaw)])

    def in_view(self, point, base_position, base_yaw: float, margin: float = 0.0) -> bool:
        """Whether a world point projects inside both images (margin in pixels)."""
        for cam in (self.left, self.right):
            u, v = cam.project(point, base_position, base_yaw)[0]
            if not (margin <= u <= self.size - margin and margin <= v <= self.size - margin):
                return False
        return True
