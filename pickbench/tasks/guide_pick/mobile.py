"""The omnidirectional mobile manipulator: a holonomic base carrying the xArm and a stereo camera.

The base is kinematic (a mass-0 body moved every physics step, the arm's fixed base moved with it: joint
error under 5e-5 rad, GUIDE §8); the arm, the gripper and the objects are simulated by physics.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pybullet as p

from pickbench.sim import xarm
from pickbench.sim.camera import StereoCamera
from pickbench.sim.world import eased_fractions

MOTIONS = ("forward", "backward", "left", "right", "turn_left", "turn_right", "stop")
# Unit displacement of each motion in the base frame: (forward, left, turn).
_DIRECTIONS = {
    "forward": (1, 0, 0), "backward": (-1, 0, 0), "left": (0, 1, 0), "right": (0, -1, 0),
    "turn_left": (0, 0, 1), "turn_right": (0, 0, -1), "stop": (0, 0, 0),
}
BASE_TOP = 0.25
# The base stands on the floor (its wheels are not modelled): anything it drives into is a collision.
BASE_HALF_EXTENTS = (0.22, 0.18, BASE_TOP / 2)
ARM_MOUNT = (0.12, 0.0, BASE_TOP)  # the arm's base in the robot frame
# Where the arm reaches top-down grasps of floor objects, in the robot frame (GUIDE §8: x 0.35-0.78 m ahead).
REACH_X = (0.36, 0.78)
REACH_Y = 0.20
# The arm folded up and back while driving, clear of the camera's view (solved once by IK, see tuck_angles).
TUCK_TARGET = (0.02, 0.0, 0.62)


def tuck_angles(kinematics: xarm.Kinematics) -> np.ndarray:
    """The arm's driving pose: folded up and back, out of the camera's view."""
    return kinematics.inverse(TUCK_TARGET, xarm.top_down(0.0), seed=np.zeros(6)).angles


@functools.lru_cache(maxsize=None)
def _tucked_arm_links_in_view(camera: StereoCamera, tuck: tuple[float, ...]) -> frozenset[str]:
    def place(client: int, visuals: bool) -> int:
        robot = MobileManipulator(client, camera, np.array(tuck), arm_visuals=visuals)
        robot.place((0.0, 0.0), 0.0)
        return robot.arm.id

    return xarm.links_in_view(place, [(pinhole, (0.0, 0.0, 0.0), 0.0) for pinhole in (camera.left, camera.right)])


def observed_arm_visuals(camera: StereoCamera, tuck: np.ndarray) -> bool | frozenset[str]:
    """The links of the tucked arm whose visual shapes a world to be observed loads (xarm.urdf_path): those that
    can show in either camera's image (xarm.links_in_view), found once per camera and tuck (cached; the paper's
    camera sees none). The arm is tucked whenever the robot observes (place tucks it; driving holds it, to
    within millimetres), and TinyRenderer's default light casts no shadows, so the other links' visual meshes
    change no pixel and can be left out. The EGL renderer's light casts shadows: there every link keeps them."""
    if camera.renderer == "egl":
        return True
    return _tucked_arm_links_in_view(camera, tuple(float(a) for a in tuck))


def to_world(base_xy, base_yaw: float, local) -> np.ndarray:
    """A point of the robot frame in world coordinates."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    local = np.asarray(local, dtype=float)
    return np.array([base_xy[0] + c * local[0] - s * local[1], base_xy[1] + s * local[0] + c * local[1],
                     local[2] if len(local) > 2 else 0.0])


def to_base(base_xy, base_yaw: float, point) -> np.ndarray:
    """A world point in the robot frame."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    dx, dy = point[0] - base_xy[0], point[1] - base_xy[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, point[2]])


class MobileManipulator:
    def __init__(self, client: int, camera: StereoCamera, tuck: np.ndarray, visuals: bool = True,
                 arm_visuals: bool | frozenset[str] = True):
        """tuck: the arm's driving pose (tuck_angles, solved once by whoever builds robots again and again).
        visuals=False: a robot that cannot observe, its arm without its visual shapes (xarm.load). arm_visuals:
        which of an observing robot's arm links have them (xarm.urdf_path): all, or those that can show
        (observed_arm_visuals); the others change no pixel and cost most of a render."""
        self.client = client
        self.camera = camera
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=BASE_HALF_EXTENTS, physicsClientId=client)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=BASE_HALF_EXTENTS,
                                     rgbaColor=(0.25, 0.25, 0.3, 1), physicsClientId=client)
        self.base = p.createMultiBody(0, shape, visual, [0, 0, BASE_TOP - BASE_HALF_EXTENTS[2]],
                                      physicsClientId=client)
        self.xy = np.zeros(2)
        self.yaw = 0.0
        self._pose_xy = self.xy.copy()  # where the kinematic bodies are this physics step
        self._pose_yaw = 0.0
        self.touched: set[int] = set()  # bodies the base touched while driving (checked every physics step)
        self.watch: tuple[int, ...] = ()
        self.arm = xarm.Arm(client, xarm.load(client, list(ARM_MOUNT), visuals=arm_visuals if visuals else False),
                            on_step=self._place_bodies)
        self.visuals = visuals
        self.tuck = tuck

    def _place_bodies(self) -> None:
        yaw = self._pose_yaw
        orientation = p.getQuaternionFromEuler((0, 0, yaw))
        base_centre = to_world(self._pose_xy, yaw, (0, 0, BASE_TOP - BASE_HALF_EXTENTS[2]))
        p.resetBasePositionAndOrientation(self.base, base_centre.tolist(), orientation, physicsClientId=self.client)
        p.resetBasePositionAndOrientation(self.arm.id, to_world(self._pose_xy, yaw, ARM_MOUNT).tolist(),
                                          orientation, physicsClientId=self.client)

    def place(self, xy, yaw: float) -> None:
        """Put the robot at a planar pose with the arm tucked (no physics: for the start of an episode)."""
        self.xy, self.yaw = np.asarray(xy, dtype=float), float(yaw)
        self._pose_xy, self._pose_yaw = self.xy.copy(), self.yaw
        self._place_bodies()
        self.arm.reset_arm(self.tuck)

    def drive(self, motion: str, step_length: float, turn: float, seconds: float, drift, rng) -> None:
        """Execute one motion command: a fixed step, with wheel drift on its length, heading and yaw.

        drift: (relative length sd, heading sd in radians, yaw sd in radians), drawn from rng. The relative
        sd scales a turn's size too (a turn is the wheels' travel as much as a step is).
        """
        forward, left, spin = _DIRECTIONS[motion]
        length_sd, heading_sd, yaw_sd = drift
        length = step_length * max(0.0, 1.0 + rng.normal(0.0, length_sd)) if (forward or left) else 0.0
        heading = math.atan2(left, forward) + rng.normal(0.0, heading_sd) if (forward or left) else 0.0
        dyaw = spin * turn * max(0.0, 1.0 + rng.normal(0.0, length_sd)) + rng.normal(0.0, yaw_sd)
        start_xy, start_yaw = self.xy.copy(), self.yaw
        delta_world = to_world((0, 0), start_yaw, (length * math.cos(heading), length * math.sin(heading)))[:2]
        for s in eased_fractions(seconds):
            self._pose_xy = start_xy + s * delta_world
            self._pose_yaw = start_yaw + s * dyaw
            self.arm.step()
            # The base is moved kinematically and could pass through a body between two checks: look every step.
            self.touched.update(b for b in self.watch if self._touching(b))
        self.xy, self.yaw = self._pose_xy.copy(), self._pose_yaw

    def observe(self) -> np.ndarray:
        """The stereo pair the policy sees, uint8 (2, H, W, 3)."""
        if not self.visuals:
            raise RuntimeError("this robot was built without the arm's visual shapes, only to drive and pick: "
                               "reset the scene with visuals=True to observe")
        return self.camera.render(self.client, (*self.xy, 0.0), self.yaw)

    def _touching(self, body: int) -> bool:
        return bool(p.getContactPoints(self.base, body, physicsClientId=self.client)
                    or p.getContactPoints(self.arm.id, body, physicsClientId=self.client))
