"""The small graspable objects: where they come from, how they stand, and their narrowest width."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pickbench.sim.world import data_path

MASS = 0.1
FRICTION = 1.0


@dataclass(frozen=True)
class ObjectKind:
    urdf: str | None  # a pybullet_data URDF, or None for a primitive built here
    upright: tuple[float, float, float] = (0.0, 0.0, 0.0)  # euler that stands it on the floor
    cylinder: tuple[float, float] | None = None  # (radius, height) for the primitive cylinder
    # Turning the object by this much about z leaves its grasp the same (pi: any two-finger grasp; pi/2: a
    # square; 0: round, every yaw is as good). The expert picks the equivalent yaw nearest zero, so that
    # symmetric objects get consistent labels.
    symmetry: float = math.pi


# The duck stands with euler (pi/2, 0, 0); the random_urdfs 003 and 009 fit the 8 cm opening from above.
CATALOGUE: dict[str, ObjectKind] = {
    "duck": ObjectKind("duck_vhacd.urdf", upright=(math.pi / 2, 0.0, 0.0)),
    "cube": ObjectKind("cube_small.urdf", symmetry=math.pi / 2),
    "cylinder": ObjectKind(None, cylinder=(0.02, 0.07), symmetry=0.0),
    "random_003": ObjectKind("random_urdfs/003/003.urdf"),
    "random_009": ObjectKind("random_urdfs/009/009.urdf"),
}


def spawn(client: int, name: str, xy, yaw: float, colour) -> int:
    """Put an object on the floor (z = 0) at xy, turned by yaw, resting rather than dropped."""
    kind = CATALOGUE[name]
    orientation = p.getQuaternionFromEuler((kind.upright[0], kind.upright[1], kind.upright[2] + yaw))
    if kind.urdf is not None:
        body = p.loadURDF(data_path(kind.urdf), [0, 0, 1], orientation, physicsClientId=client)
    else:
        radius, height = kind.cylinder
        shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=client)
        visual = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, physicsClientId=client)
        body = p.createMultiBody(MASS, shape, visual, [0, 0, 1], orientation, physicsClientId=client)
    p.changeDynamics(body, -1, mass=MASS, lateralFriction=FRICTION, spinningFriction=0.001,
                     rollingFriction=0.0005, physicsClientId=client)
    p.changeVisualShape(body, -1, rgbaColor=list(colour) + [1.0], physicsClientId=client)
    low, high = p.getAABB(body, physicsClientId=client)
    position, _ = p.getBasePositionAndOrientation(body, physicsClientId=client)
    centre = (np.array(low) + np.array(high)) / 2
    offset = np.array(position) - centre
    rest = np.array([xy[0], xy[1], (high[2] - low[2]) / 2 + 0.0005]) + offset
    p.resetBasePositionAndOrientation(body, rest.tolist(), orientation, physicsClientId=client)
    return body


def centre(client: int, body: int) -> np.ndarray:
    low, high = p.getAABB(body, physicsClientId=client)
    return (np.array(low) + np.array(high)) / 2


def narrow_axis_yaw(client: int, body: int, name: str) -> float:
    """World yaw of the object's narrowest horizontal width (the direction the fingers should close along).

    Measured on the object's own shape: its extents in its upright pose tell which of its horizontal axes is
    narrower; the current orientation turns that axis into the world.
    """
    kind = CATALOGUE[name]
    extents = _upright_extents(name)
    local_axis = np.array([1.0, 0.0, 0.0]) if extents[0] <= extents[1] else np.array([0.0, 1.0, 0.0])
    _, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client)
    upright = np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(kind.upright))).reshape(3, 3)
    current = np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    # The upright pose is upright * (model axes); the axis in the upright frame maps through current * upright^T.
    world_axis = current @ upright.T @ local_axis
    return math.atan2(world_axis[1], world_axis[0])


_EXTENTS: dict[str, np.ndarray] = {}


def _upright_extents(name: str) -> np.ndarray:
    """Horizontal extents (x, y) of an object standing upright with yaw 0, measured once in a scratch client."""
    if name not in _EXTENTS:
        client = p.connect(p.DIRECT)
        try:
            body = spawn(client, name, (0.0, 0.0), 0.0, (1.0, 1.0, 1.0))
            low, high = p.getAABB(body, physicsClientId=client)
            _EXTENTS[name] = np.array(high[:2]) - np.array(low[:2])
        finally:
            p.disconnect(client)
    return _EXTENTS[name]
