"""The guide_pick world: a floor, the mobile manipulator and one object; episodes, motions and picks."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pickbench.core import catalogue
from pickbench.core.catalogue import data_path
from pickbench.core.errors import ParamsError
from pickbench.sim import experts, objects, xarm
from pickbench.sim.camera import StereoCamera
from pickbench.sim.world import connect, disconnect, reset
from pickbench.tasks.guide_pick.mobile import (ARM_MOUNT, REACH_X, REACH_Y, MobileManipulator, to_base, tuck_angles,
                                               observed_arm_visuals)

LIFT_HEIGHT = 0.15  # how far the gripper rises after closing
PREGRASP_HEIGHT = 0.10
SUCCESS_RISE = 0.05  # the object must be this much above where it rested, held by both fingers, 1 s later
SETTLE_SECONDS = 1.0


@dataclass(frozen=True)
class WorldSettings:
    objects: tuple[str, ...]
    camera: StereoCamera
    step_length: float
    turn_deg: float
    move_seconds: float
    drift: tuple[float, float, float]  # relative length sd, heading sd (deg), yaw sd (deg)
    band: experts.StopBand
    step_limit: int


@dataclass
class PickOutcome:
    success: bool
    # "success", "unreachable", "self_collision", "missed", "dropped", or "through_floor" (a simulator fault)
    reason: str
    rise: float


class GuidePickScene:
    """The world of one episode at a time: every reset empties the physics client (world.reset) and builds it
    again.

    A world kept from episode to episode (the object removed, the robot placed again) carried the solver's
    state from one pick into the next: the same pick from the same stop pose, bit-identical in every pose,
    ended "success" or "dropped" depending on the picks before it in the process, so a result could depend on
    the trials a worker ran before it. An emptied client is built by the same loads in the same order, so an
    episode is a function of its generator alone (tests/test_determinism.py). The client is kept, not made
    anew, for the EGL renderer, whose plugin takes a third of a second to load in a client."""

    def __init__(self, settings: WorldSettings):
        self.settings = settings
        self.kinematics = xarm.Kinematics(ARM_MOUNT)
        self.tuck = tuck_angles(self.kinematics)
        # The arm's links whose visual shapes an observed world needs: none while the tucked arm is out of view,
        # and without them a stereo pair renders in under half the time, to the same bits (tests/test_sim.py).
        self.arm_visuals = observed_arm_visuals(settings.camera, self.tuck)
        self.client = None
        self.robot = None
        self.object = None
        self.object_name = None

    def close(self) -> None:
        self.kinematics.close()
        if self.client is not None:
            disconnect(self.client)

    def _new_world(self, visuals: bool) -> None:
        if self.client is None:
            self.client = connect(self.settings.camera.renderer)
        else:
            reset(self.client)
        p.loadURDF(data_path("plane.urdf"), physicsClientId=self.client)
        self.robot = MobileManipulator(self.client, self.settings.camera, self.tuck, visuals, self.arm_visuals)

    # episode set-up ------------------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, distance: float, max_bearing_deg: float, visuals: bool = True) -> dict:
        """A new episode: the robot at a random heading, one object at `distance` (m) from the base centre, at a
        bearing within max_bearing_deg and in view of both cameras. Returns what was drawn. visuals=False
        rebuilds an episode only to drive and pick in it (rollout.rebuild): the arm without its visual shapes,
        which take no part in the physics but most of its load (xarm.urdf_path); it cannot be observed."""
        self._new_world(visuals)
        name = self.settings.objects[int(rng.integers(len(self.settings.objects)))]
        base_yaw = float(rng.uniform(-math.pi, math.pi))
        self.robot.place((0.0, 0.0), base_yaw)
        for _ in range(100):
            bearing = math.radians(float(rng.uniform(-max_bearing_deg, max_bearing_deg)))
            xy = (distance * math.cos(base_yaw + bearing), distance * math.sin(base_yaw + bearing))
            if self.settings.camera.in_view((xy[0], xy[1], 0.03), (0.0, 0.0, 0.0), base_yaw, margin=8):
                break
        else:
            raise ParamsError(f"no bearing within {max_bearing_deg} deg puts an object at {distance} m in view of "
                              f"both cameras: lower demos.guide_pick.bearing_deg and evaluate.guide_pick.bearing_deg, "
                              f"keep the distances (demos.guide_pick.distance_min/max, evaluate.guide_pick.distances) "
                              f"where the cameras see the floor, or change guide_pick.camera (pitch_deg, fov_deg)")
        yaw = float(rng.uniform(-math.pi, math.pi))
        colour = rng.uniform(0.15, 1.0, size=3)
        self.object = objects.spawn(self.client, name, xy, yaw, colour)
        self.object_name = name
        self.robot.watch = (self.object,)
        self.robot.touched = set()
        self.robot.arm.hold(SETTLE_SECONDS)
        self.rest_height = float(objects.centre(self.client, self.object)[2])
        return {"object": name, "distance": distance, "bearing_deg": math.degrees(bearing), "yaw": yaw}

    # what the robot sees and does ----------------------------------------------------------------------------
    def observe(self) -> np.ndarray:
        return self.robot.observe()

    def drive(self, motion: str, rng: np.random.Generator) -> None:
        s = self.settings
        drift = (s.drift[0], math.radians(s.drift[1]), math.radians(s.drift[2]))
        self.robot.drive(motion, s.step_length, math.radians(s.turn_deg), s.move_seconds, drift, rng)

    @property
    def collided(self) -> bool:
        """Whether the robot touched the object while driving, this episode."""
        return self.object in self.robot.touched

    def pick(self, grasp_angles) -> PickOutcome:
        """Execute a grasp given as six arm joint angles: pre-grasp above, down, close, lift, hold; judged by physics.
        A failed pick that left the object under the floor is named by that fault."""
        outcome = self._execute_pick(grasp_angles)
        fault = None if outcome.success else objects.fault(self.client, self.object, 0.0)
        return outcome if fault is None else PickOutcome(False, fault, outcome.rise)

    def _execute_pick(self, grasp_angles) -> PickOutcome:
        kin, arm = self.kinematics, self.robot.arm
        position, orientation = kin.forward(grasp_angles)
        above = kin.inverse(position + [0, 0, PREGRASP_HEIGHT], orientation, seed=grasp_angles)
        lifted = kin.inverse(position + [0, 0, LIFT_HEIGHT], orientation, seed=grasp_angles)
        if not (above.ok and lifted.ok):
            return PickOutcome(False, "unreachable", 0.0)
        if any(kin.self_collision(angles) for angles in (above.angles, grasp_angles, lifted.angles)):
            return PickOutcome(False, "self_collision", 0.0)
        arm.move(above.angles, xarm.GRIPPER_OPEN, 1.0)
        arm.move(grasp_angles, xarm.GRIPPER_OPEN, 0.75)
        arm.move(grasp_angles, xarm.GRIPPER_CLOSED, 1.0)
        arm.hold(0.25)
        touched = bool(arm.touching(self.object))
        arm.move(lifted.angles, xarm.GRIPPER_CLOSED, 1.0)
        arm.hold(1.0)
        rise = float(objects.centre(self.client, self.object)[2]) - self.rest_height
        held = arm.touching(self.object) == set(xarm.FINGERS)
        if rise >= SUCCESS_RISE and held:
            return PickOutcome(True, "success", rise)
        return PickOutcome(False, "dropped" if touched else "missed", rise)

    # the simulator's state: for the experts, for naming failures and for checks, never for the policy -------
    def pose(self) -> tuple[np.ndarray, ...]:
        """The robot's planar pose (x, y, yaw), its arm's joint angles and the object's position and orientation:
        what a trial rebuilt for another picking head must reach again (rollout.rebuild)."""
        position, orientation = p.getBasePositionAndOrientation(self.object, physicsClientId=self.client)
        return (np.array([*self.robot.xy, self.robot.yaw]), self.robot.arm.arm_angles(), np.array(position),
                np.array(orientation))

    def object_in_base(self) -> np.ndarray:
        centre = objects.centre(self.client, self.object)
        return to_base(self.robot.xy, self.robot.yaw, centre)

    def object_in_reach(self) -> bool:
        x, y, _ = self.object_in_base()
        return REACH_X[0] <= x <= REACH_X[1] and abs(y) <= REACH_Y

    def object_in_view(self) -> bool:
        centre = objects.centre(self.client, self.object)
        return self.settings.camera.in_view(centre, (*self.robot.xy, 0.0), self.robot.yaw)

    def expert_motion(self) -> str:
        return experts.motion(self.object_in_base(), self.settings.band)

    def expert_grasp(self) -> experts.Grasp:
        narrow = objects.narrow_axis_yaw(self.client, self.object, self.object_name) - self.robot.yaw
        symmetry = catalogue.kind(self.object_name).symmetry
        return experts.grasp(self.object_in_base(), narrow, symmetry, xarm.FINGERTIP_DEPTH)

    def grasp_angles(self, grasp: experts.Grasp) -> xarm.IKResult:
        """IK for a top-down grasp in the robot frame."""
        return self.kinematics.inverse(grasp.position, xarm.top_down(grasp.yaw), seed=self.tuck)


def world_settings(world, drift_scale: float = 1.0) -> WorldSettings:
    """The sim's settings from the typed `guide_pick` params section (schema.GuidePickWorld), its wheel drift
    times drift_scale (evaluate.guide_pick.drift_scale: the evaluation's drift sweep)."""
    cam = world.camera
    band = world.stop_band
    return WorldSettings(
        objects=world.objects,
        camera=StereoCamera((cam.forward, 0.0, cam.height), cam.baseline, cam.pitch_deg, cam.fov_deg, cam.size,
                            cam.renderer),
        step_length=world.step_length, turn_deg=world.turn_deg, move_seconds=world.move_seconds,
        drift=(drift_scale * world.drift.length, drift_scale * world.drift.heading_deg,
               drift_scale * world.drift.yaw_deg),
        band=experts.StopBand(band.x_min, band.x_max, band.y_max, band.turn_beyond, band.turn_above_deg),
        step_limit=world.step_limit)
