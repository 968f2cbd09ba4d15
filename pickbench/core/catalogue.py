"""The objects the worlds can spawn, by name, and where their shapes come from; no simulator is imported here, so
that checking params needs none.

A name is one of:
- the hand-made objects of BUILT (a few of pybullet_data's meshes set upright, and primitives sized like tools);
- `random_NNN`, pybullet_data's random_urdfs/NNN (000 to 999);
- the path of another of pybullet_data's URDFs without `.urdf` (`teddy_vhacd`, `objects/mug`; `lego` for
  lego/lego.urdf);
- a path to a URDF of your own, ending in `.urdf`, relative to the repository's root (or absolute). DVC does not
  see such a file's content: keep it in the repository and list it as a dependency where it changes.

Whether an object can be grasped at all is not listed here: the cobot's oracle tries it
(pickbench/tasks/cobot_grasp/graspable.py).
"""
from __future__ import annotations

import functools
import math
import os
import re
from dataclasses import dataclass

import pybullet_data


@dataclass(frozen=True)
class ObjectKind:
    urdf: str | None  # a URDF's absolute path, or None for a primitive built here
    upright: tuple[float, float, float] = (0.0, 0.0, 0.0)  # euler that stands it on the floor
    # A primitive built here: ("cylinder", radius, height), ("capsule", radius, length) or ("box", x, y, z)
    # (full sizes). Capsules and cylinders stand along z; `upright` lays them down.
    primitive: tuple | None = None
    # Turning the object by this much about z leaves its grasp the same (pi: any two-finger grasp; pi/2: a
    # square; 0: round, every yaw is as good). The expert picks the equivalent yaw nearest zero, so that
    # symmetric objects get consistent labels. An object not in BUILT gets pi.
    symmetry: float = math.pi


def data_path(name: str) -> str:
    """Path of a file in pybullet_data (robots, the duck, the table, random_urdfs)."""
    return os.path.join(pybullet_data.getDataPath(), name)


# The duck stands with euler (pi/2, 0, 0).
# The screwdriver is the 15 cm x 1.8 cm capsule of GUIDE §8, lying down: elongated, like paper 2's unseen object;
# the marker (10 x 2.2 cm) is a shorter, thicker one for the seen set.
BUILT: dict[str, ObjectKind] = {
    "duck": ObjectKind(data_path("duck_vhacd.urdf"), upright=(math.pi / 2, 0.0, 0.0)),
    "cube": ObjectKind(data_path("cube_small.urdf"), symmetry=math.pi / 2),
    "cylinder": ObjectKind(None, primitive=("cylinder", 0.02, 0.07), symmetry=0.0),
    "screwdriver": ObjectKind(None, upright=(math.pi / 2, 0.0, 0.0), primitive=("capsule", 0.009, 0.132)),
    "marker": ObjectKind(None, upright=(math.pi / 2, 0.0, 0.0), primitive=("capsule", 0.011, 0.08)),
    "bar": ObjectKind(None, primitive=("box", 0.025, 0.11, 0.03)),
    "block": ObjectKind(None, primitive=("box", 0.04, 0.065, 0.035)),
}
RANDOM = re.compile(r"random_(\d{3})")
NAMES_HELP = ("valid: " + ", ".join(BUILT) + "; random_000 to random_999 (pybullet_data's random_urdfs); another "
              "pybullet_data URDF's path without .urdf (teddy_vhacd, objects/mug, lego); or a path to a .urdf "
              "file of your own")


def _urdf(name: str) -> str | None:
    """The URDF file a name that is not BUILT stands for, or None where there is none."""
    match = RANDOM.fullmatch(name)
    if match:
        candidates = [data_path(f"random_urdfs/{match[1]}/{match[1]}.urdf")]
    elif name.endswith(".urdf"):
        candidates = [os.path.abspath(name)]
    else:
        candidates = [data_path(f"{name}.urdf"), data_path(f"{name}/{os.path.basename(name)}.urdf")]
    return next((path for path in candidates if os.path.isfile(path)), None)


def exists(name: str) -> bool:
    """Whether `name` stands for an object (see the module's docstring)."""
    return name in BUILT or _urdf(name) is not None


@functools.cache
def kind(name: str) -> ObjectKind:
    """The object a name stands for (see the module's docstring); KeyError where it stands for none."""
    if name in BUILT:
        return BUILT[name]
    urdf = _urdf(name)
    if urdf is None:
        raise KeyError(f"{name!r} names no object; {NAMES_HELP}")
    return ObjectKind(urdf)
