"""The small graspable objects in the simulator: put on a surface, where they are, and their narrowest width.
Which objects there are, by name: pickbench/core/catalogue.py."""
from __future__ import annotations

import math

import numpy as np
import pybullet as p

from pickbench.core import catalogue

MASS = 0.1
FRICTION = 1.0
TUNNEL_DEPTH = 0.02  # m below the floor plane: an object's centre there has gone through it
FALL_DEPTH = 0.1  # m below the surface it was put on: an object's centre there has fallen off


def _primitive(client: int, primitive: tuple, orientation) -> int:
    kind, *size = primitive
    if kind == "box":
        half = [s / 2 for s in size]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    else:
        geom = p.GEOM_CYLINDER if kind == "cylinder" else p.GEOM_CAPSULE
        radius, length = size
        shape = p.createCollisionShape(geom, radius=radius, height=length, physicsClientId=client)
        visual = p.createVisualShape(geom, radius=radius, length=length, physicsClientId=client)
    return p.createMultiBody(MASS, shape, visual, [0, 0, 1], orientation, physicsClientId=client)


def spawn(client: int, name: str, xy, yaw: float, colour, floor: float = 0.0) -> int:
    """Put an object on a surface at height `floor` (the floor, or a table top) at xy, turned by yaw, resting
    rather than dropped."""
    kind = catalogue.kind(name)
    orientation = p.getQuaternionFromEuler((kind.upright[0], kind.upright[1], kind.upright[2] + yaw))
    if kind.urdf is not None:
        body = p.loadURDF(kind.urdf, [0, 0, 1], orientation, physicsClientId=client)
    else:
        body = _primitive(client, kind.primitive, orientation)
    p.changeDynamics(body, -1, mass=MASS, lateralFriction=FRICTION, spinningFriction=0.001,
                     rollingFriction=0.0005, physicsClientId=client)
    p.changeVisualShape(body, -1, rgbaColor=list(colour) + [1.0], physicsClientId=client)
    low, high = p.getAABB(body, physicsClientId=client)
    position, _ = p.getBasePositionAndOrientation(body, physicsClientId=client)
    centre = (np.array(low) + np.array(high)) / 2
    offset = np.array(position) - centre
    rest = np.array([xy[0], xy[1], floor + (high[2] - low[2]) / 2 + 0.0005]) + offset
    p.resetBasePositionAndOrientation(body, rest.tolist(), orientation, physicsClientId=client)
    return body


def centre(client: int, body: int) -> np.ndarray:
    low, high = p.getAABB(body, physicsClientId=client)
    return (np.array(low) + np.array(high)) / 2


def fault(client: int, body: int, surface: float) -> str | None:
    """A simulator fault that ends an episode, from where the object is: 'through_floor' when its centre is
    below the floor plane (z 0: it tunnelled), 'off_table' when it has fallen from `surface` (the table top it
    was put on); None when neither."""
    z = float(centre(client, body)[2])
    if z < -TUNNEL_DEPTH:
        return "through_floor"
    if z < surface - FALL_DEPTH:
        return "off_table"
    return None


def narrow_axis_yaw(client: int, body: int, name: str) -> float:
    """World yaw of the object's narrowest horizontal width (the direction the fingers should close along).

    Measured on the object's own shape: its extents in its upright pose tell which of its horizontal axes is
    narrower; the current orientation turns that axis into the world.
    """
    kind = catalogue.kind(name)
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
