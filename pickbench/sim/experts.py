"""The scripted experts of guide_pick. They read the simulator's state; nothing else may.

Expert 1 chooses the motion that brings the base to a pick pose facing the object (GUIDE §8: turn to face it
while it is far and off to a side, then forward or back, then sideways, stop inside the band).
Expert 2 gives the grasp: top-down at the object's centre, the fingers closing across its narrowest width.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StopBand:
    """Where, in the robot frame, the object must be for the expert to stop (x ahead, |y| to the side)."""

    x_min: float
    x_max: float
    y_max: float
    turn_beyond: float  # turn to face the object while it is farther than this (m) ...
    turn_above_deg: float  # ... and its bearing exceeds this


def motion(object_in_base, band: StopBand) -> str:
    x, y = float(object_in_base[0]), float(object_in_base[1])
    distance, bearing = math.hypot(x, y), math.degrees(math.atan2(y, x))
    if distance > band.turn_beyond and abs(bearing) > band.turn_above_deg:
        return "turn_left" if bearing > 0 else "turn_right"
    if x > band.x_max:
        return "forward"
    if x < band.x_min:
        return "backward"
    if abs(y) > band.y_max:
        return "left" if y > 0 else "right"
    return "stop"


def fold(angle: float, period: float) -> float:
    """An angle folded into [-period/2, period/2): the equivalent grasp yaw nearest zero (0 for period 0)."""
    if period <= 0:
        return 0.0
    return (angle + period / 2) % period - period / 2


@dataclass(frozen=True)
class Grasp:
    """A top-down grasp in the robot frame: link 7's position and the gripper's yaw."""

    position: np.ndarray
    yaw: float


def grasp(object_centre_in_base, narrow_yaw_in_base: float, symmetry: float, fingertip_depth: float,
          min_fingertip_height: float = 0.015) -> Grasp:
    """Fingertips at the object's centre height, closing along its narrowest width.

    At yaw psi the fingers close along psi + 90 degrees, so psi = narrow yaw - 90 degrees, folded by the
    object's symmetry (a half turn for any two-finger grasp).
    """
    x, y, z = (float(v) for v in object_centre_in_base)
    position = np.array([x, y, max(z, min_fingertip_height) + fingertip_depth])
    return Grasp(position, fold(narrow_yaw_in_base - math.pi / 2, symmetry))
