"""The cobot_grasp world: a table, the xArm fixed at its edge, a fixed RGB-D camera, a few objects.

Every episode starts from a fresh simulation (resetSimulation, then the same loads in the same order), so a
scene is a pure function of its generator: the evaluation renders a scene in one process and executes the
grasps on the same scene rebuilt in another, and the number of worker processes cannot change a result.
The grasp is the paper's: top-down to a table position, a fixed wrist angle (or one of a few in the
rotation variant), close, lift; success only when physics says an object was raised and is still held.
A world with `look` settings (the cobot_grasp_hard task) adds a harder look to every scene (appearance.py):
the same objects where the plain scene of that seed has them, seen on a patterned table, in another light,
beside flat patches and solid distractor boxes (too wide to grasp, clear of the targets), with noisy depth.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pickbench.sim import objects, xarm
from pickbench.sim.camera import Pinhole
from pickbench.sim.experts import fold
from pickbench.core import catalogue
from pickbench.core.catalogue import data_path
from pickbench.sim.world import connect, disconnect, reset
from pickbench.tasks.cobot_grasp import appearance

TABLE_POSITION = (0.5, 0.0, 0.0)
TABLE_TOP = 0.626  # z of table/table.urdf's top surface
ARM_BASE = (0.0, 0.0, TABLE_TOP)
# Where the arm waits while the camera takes its picture: raised and turned aside, out of the work area.
HOME_TARGET = (0.12, -0.28, TABLE_TOP + 0.35)
CELL_HEIGHT = 0.02  # m above the table: where cell centres are projected into the camera (typical object middle)
PREGRASP_HEIGHT = 0.12
LIFT_HEIGHT = 0.15
# The object must be this much above where it rested, held by both fingers, after the lifted hold.
SUCCESS_RISE = 0.05
SETTLE_SECONDS = 0.5
# pybullet's default, which resetSimulation restores (not the 80 world.connect sets): the committed cobot_grasp
# results ran at it, and GUIDE §8 measured 50-100 to work. Scenes always settle at it, so that the pictures do
# not depend on how the grasps are carried out (GraspPhysics).
SOLVER_ITERATIONS = 50
# The last three are simulator faults: the arm folded into itself, an object left the table or the floor.
REASONS = ("success", "closed_on_nothing", "dropped", "on_distractor", "unreachable", "collision", "self_collision",
           "off_table", "through_floor")


@dataclass(frozen=True)
class GraspPhysics:
    """How a grasp is carried out, from the `cobot_grasp_physics` params section: the solver's iterations while
    grasping and the seconds of each move (schema.GraspMoves says what each is)."""

    solver_iterations: int
    above: float
    down: float
    close: float
    closed_hold: float
    lift: float
    lifted_hold: float


@dataclass(frozen=True)
class CobotWorld:
    """The world's settings, from the typed `cobot_grasp` params section (see world_settings)."""

    seen: tuple[str, ...]
    unseen: tuple[str, ...]
    wide: tuple[str, ...]
    objects_min: int
    objects_max: int
    min_separation: float
    area_centre_x: float
    area_side: float
    placement_margin: float
    grid_cells: int
    wrist_angles: int
    angle_tolerance_deg: float
    grasp_height: float
    camera: Pinhole
    depth_near: float
    depth_far: float
    look: appearance.LookSettings | None = None  # None: the plain scene (one table colour, the default light)
    # None: a world only rendered or learned from (the training stages, which do not read cobot_grasp_physics)
    physics: GraspPhysics | None = None

    @property
    def camera_base(self) -> tuple[tuple[float, float, float], float]:
        """The frame the camera's pose is given in: the work area's centre on the table, facing the robot."""
        return (self.area_centre_x, 0.0, TABLE_TOP), math.pi

    def cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres along x (rows, away from the robot) and y (columns), m."""
        cell = self.area_side / self.grid_cells
        offsets = -self.area_side / 2 + (np.arange(self.grid_cells) + 0.5) * cell
        return self.area_centre_x + offsets, offsets.copy()

    def wrist_yaws(self, variant: str) -> np.ndarray:
        """The gripper yaws an action variant chooses from: the paper's fixed wrist, or `wrist_angles` over
        half a turn."""
        if variant == "fixed":
            return np.zeros(1)
        return np.arange(self.wrist_angles) * math.pi / self.wrist_angles

    def table_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Where table points (..., 2) at CELL_HEIGHT project in the image: (..., 2) pixel (column, row)."""
        xy = np.asarray(xy, dtype=float)
        points = np.concatenate([xy.reshape(-1, 2), np.full((xy[..., 0].size, 1), TABLE_TOP + CELL_HEIGHT)], 1)
        base, yaw = self.camera_base
        return self.camera.project(points, base, yaw).reshape(*xy.shape[:-1], 2)

    def cell_pixels(self) -> np.ndarray:
        """Where each cell centre projects in the image: (rows, cols, 2) pixel (column, row)."""
        xs, ys = self.cells()
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return self.table_pixels(np.stack([gx, gy], -1))


@dataclass
class GraspOutcome:
    reason: str  # one of REASONS
    rise: float

    @property
    def success(self) -> bool:
        return self.reason == "success"


@functools.lru_cache(maxsize=None)
def _home_arm_links_in_view(camera: Pinhole, camera_base, home: tuple[float, ...]) -> frozenset[str]:
    def place(client: int, visuals: bool) -> int:
        arm = xarm.Arm(client, xarm.load(client, list(ARM_BASE), visuals=visuals))
        arm.reset_arm(np.array(home))
        return arm.id

    return xarm.links_in_view(place, [(camera, *camera_base)])


def rendered_arm_visuals(world: CobotWorld, home: np.ndarray) -> bool | frozenset[str]:
    """Which of the arm's links a scene to be rendered loads with their visual shapes (xarm.urdf_path): those
    that can show from the camera at the home pose, where the arm is whenever the scene is observed (found
    once per camera and pose, cached: link_base alone with the paper's camera), or all of them where shadows
    fall from links out of view: where the world's look lights the scene (appearance.light), and in the EGL
    renderer, whose default light casts shadows."""
    if world.look is not None and world.look.lighting or world.camera.renderer == "egl":
        return True
    return _home_arm_links_in_view(world.camera, world.camera_base, tuple(float(a) for a in home))


class CobotScene:
    """One physics client; `reset` rebuilds the world from scratch for every episode."""

    def __init__(self, world: CobotWorld):
        self.world = world
        self.client = connect(world.camera.renderer)
        self.kinematics = xarm.Kinematics(ARM_BASE)
        self.home = self.kinematics.inverse(HOME_TARGET, xarm.top_down(0.0), seed=np.zeros(6)).angles
        # Without the visual shapes of the links out of view a scene resets and renders in about half the time,
        # to the same bits (tests/test_cobot.py).
        self.arm_visuals = rendered_arm_visuals(world, self.home)
        self.bodies: list[int] = []
        self.names: list[str] = []
        self.distractors: list[int] = []  # the hard scene's solid distractor boxes
        self.look: appearance.Look | None = None
        self.look_rng: np.random.Generator | None = None  # draws the depth noise of this scene's picture
        self.visuals = True

    def close(self) -> None:
        self.kinematics.close()
        disconnect(self.client)

    def reset(self, rng: np.random.Generator, object_set: tuple[str, ...], visuals: bool = True) -> dict:
        """A new scene: a table of random colour and objects_min..objects_max objects of `object_set` at random
        positions and yaws in the work area, settled, then the world's look if it has one (drawn after the
        objects, so the objects stay those of the plain scene of the same generator). Returns what was drawn
        (the simulator's state, for rewards and for naming failures; never for the policy). visuals=False
        rebuilds a scene only to grasp in it: the arm without its visual shapes, which take no part in the
        physics but most of its load (xarm.urdf_path); such a scene cannot be observed. A scene to observe loads
        them only for the links that can show (rendered_arm_visuals)."""
        w, c = self.world, self.client
        # Every scene from resetSimulation, so that none depends on the scenes before it in this client. Keeping
        # the arm loaded (90 ms of a 107 ms reset, before xarm.urdf_path's hulls) settled a scene 3e-5 m apart
        # after others; with the broadphase's pairs sorted to fix that, the oracle dropped 13 of 800 objects
        # instead of 4.
        reset(c, SOLVER_ITERATIONS)
        p.loadURDF(data_path("plane.urdf"), physicsClientId=c)
        self.table = p.loadURDF(data_path("table/table.urdf"), TABLE_POSITION, physicsClientId=c)
        p.changeVisualShape(self.table, -1, rgbaColor=[*rng.uniform(0.1, 0.9, 3), 1.0], physicsClientId=c)
        self.arm = xarm.Arm(c, xarm.load(c, list(ARM_BASE), visuals=self.arm_visuals if visuals else False))
        self.visuals = visuals
        self.arm.reset_arm(self.home)
        count = int(rng.integers(w.objects_min, w.objects_max + 1))
        half = w.area_side / 2 - w.placement_margin
        placed: list[np.ndarray] = []
        for _ in range(200 * count):
            if len(placed) == count:
                break
            xy = np.array([w.area_centre_x + rng.uniform(-half, half), rng.uniform(-half, half)])
            if all(np.linalg.norm(xy - q) >= w.min_separation for q in placed):
                placed.append(xy)
        self.names = [object_set[int(rng.integers(len(object_set)))] for _ in placed]
        self.bodies = [objects.spawn(c, name, xy, float(rng.uniform(-math.pi, math.pi)), rng.uniform(0.15, 1.0, 3),
                                     floor=TABLE_TOP) for name, xy in zip(self.names, placed)]
        self.arm.hold(SETTLE_SECONDS)
        self.look, self.look_rng, self.distractors = None, None, []
        state = self.state()
        if w.look is not None:
            self.look = appearance.draw(rng, w.look, (w.area_centre_x, 0.0), w.area_side, state["centres"])
            _, self.distractors = appearance.apply(c, self.table, self.look, TABLE_TOP)
            self.look_rng = rng
        return state

    def state(self) -> dict:
        """The objects' names, centres (x, y, z), narrowest-width yaws and symmetries."""
        return {
            "names": list(self.names),
            "centres": np.array([objects.centre(self.client, b) for b in self.bodies]).reshape(-1, 3),
            "narrow_yaws": np.array([objects.narrow_axis_yaw(self.client, b, n)
                                     for b, n in zip(self.bodies, self.names)]),
            "symmetries": np.array([catalogue.kind(n).symmetry for n in self.names]),
        }

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """What the camera sees: RGB uint8 (H, W, 3) and depth as 8 bits over [depth_near, depth_far] (H, W),
        in the look's light and with its depth noise where the scene has a look."""
        if not self.visuals:
            raise RuntimeError("this scene was rebuilt without the arm's visual shapes, only to grasp in it: "
                               "reset it with visuals=True to observe it")
        w = self.world
        base, yaw = w.camera_base
        rgb, depth = w.camera.render_rgbd(self.client, base, yaw, self.look.light if self.look else None)
        if self.look is not None:
            depth = appearance.noisy_depth(depth, self.look_rng, w.look, w.depth_far)
        return rgb, depth_to_uint8(depth, w.depth_near, w.depth_far)

    def grasp(self, x: float, y: float, yaw: float) -> GraspOutcome:
        """Top-down to (x, y) with the gripper at `yaw`, close, lift, hold: judged by physics.

        Fingertips go to grasp_height above the table. A grasp whose fingers close on nothing ends there (the
        paper's robot reads its finger sensors the same way), and one that came down on a distractor box ends
        there too. A failed grasp that left an object off the table or under the floor is named by that fault.
        """
        if self.world.physics is None:
            raise RuntimeError("this world was built without its grasp physics (the cobot_grasp_physics params "
                               "section): pass it to task_world or world_settings to grasp")
        outcome = self._execute_grasp(x, y, yaw, self.world.physics)
        if not outcome.success:
            for body in self.bodies:
                fault = objects.fault(self.client, body, TABLE_TOP)
                if fault is not None:
                    return GraspOutcome(fault, outcome.rise)
        return outcome

    def _execute_grasp(self, x: float, y: float, yaw: float, physics: GraspPhysics) -> GraspOutcome:
        kin, arm = self.kinematics, self.arm
        orientation = xarm.top_down(yaw)
        z = TABLE_TOP + self.world.grasp_height + xarm.FINGERTIP_DEPTH
        targets = [kin.inverse((x, y, z + dz), orientation, seed=self.home) for dz in
                   (PREGRASP_HEIGHT, 0.0, LIFT_HEIGHT)]
        if not all(t.ok for t in targets):
            return GraspOutcome("unreachable", 0.0)
        above, down, lifted = (t.angles for t in targets)
        if any(kin.self_collision(angles) for angles in (above, down, lifted)):
            return GraspOutcome("self_collision", 0.0)
        rests = [float(objects.centre(self.client, b)[2]) for b in self.bodies]
        # Until the next reset, which settles the next scene at SOLVER_ITERATIONS again.
        p.setPhysicsEngineParameter(numSolverIterations=physics.solver_iterations, physicsClientId=self.client)
        arm.move(above, xarm.GRIPPER_OPEN, physics.above)
        arm.move(down, xarm.GRIPPER_OPEN, physics.down)
        if any(contact[3] >= xarm.EE_LINK for contact in p.getContactPoints(arm.id, self.table,
                                                                            physicsClientId=self.client)):
            return GraspOutcome("collision", 0.0)  # the gripper hit the table (the arm's base stands on it)
        if any(p.getContactPoints(arm.id, box, physicsClientId=self.client) for box in self.distractors):
            return GraspOutcome("on_distractor", 0.0)
        arm.move(down, xarm.GRIPPER_CLOSED, physics.close)
        arm.hold(physics.closed_hold)
        if not any(arm.touching(b) for b in self.bodies):
            return GraspOutcome("closed_on_nothing", 0.0)
        arm.move(lifted, xarm.GRIPPER_CLOSED, physics.lift)
        arm.hold(physics.lifted_hold)
        rises = [float(objects.centre(self.client, b)[2]) - r for b, r in zip(self.bodies, rests)]
        for body, rise in zip(self.bodies, rises):
            if rise >= SUCCESS_RISE and arm.touching(body) == set(xarm.FINGERS):
                return GraspOutcome("success", rise)
        return GraspOutcome("dropped", max(rises))


def depth_to_uint8(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """Depth in metres -> 0 (near) to 255 (far), clipped: how the depth image is handed to a trunk."""
    scaled = (np.asarray(depth) - near) / (far - near)
    return np.round(np.clip(scaled, 0.0, 1.0) * 255.0).astype(np.uint8)


def oracle_yaw(narrow_yaw: float, symmetry: float) -> float:
    """The gripper yaw that closes the fingers across the object's narrowest width (they close along yaw +
    90 degrees), folded into half a turn."""
    return fold(narrow_yaw - math.pi / 2, symmetry if symmetry > 0 else math.pi)


def closing_fits(yaws: np.ndarray, narrow_yaw: float, symmetry: float, tolerance: float) -> np.ndarray:
    """Whether fingers closing along each gripper yaw + 90 degrees lie across the object's narrowest width,
    within `tolerance` radians (any yaw fits a round object)."""
    if symmetry <= 0:
        return np.ones(len(yaws), bool)
    off = np.array([fold(y + math.pi / 2 - narrow_yaw, symmetry) for y in yaws])
    return np.abs(off) <= tolerance


def task_world(params, task: str, physics=None) -> CobotWorld:
    """A cobot task's world from its loaded params section: cobot_grasp's plain scenes, or cobot_grasp_hard's
    (the same world, `cobot_grasp_hard.world`, with its `look`); `physics`, the loaded cobot_grasp_physics
    section, for a world to grasp in."""
    if task == "cobot_grasp_hard":
        return world_settings(params.cobot_grasp_hard.world, params.cobot_grasp_hard.look, physics)
    return world_settings(params.cobot_grasp, physics=physics)


def world_settings(section, look=None, physics=None) -> CobotWorld:
    """The sim's settings from the typed `cobot_grasp` params section (schema.CobotGraspWorld) and, for the
    harder variant, its look section (schema.SceneLook); for a world to grasp in, the grasp's physics from the
    `cobot_grasp_physics` section (schema.CobotGraspPhysics)."""
    cam = section.camera
    pitch = math.radians(cam.pitch_deg)
    # The camera stands `distance` from the work area's centre, pitched down at it, on the side facing the robot.
    eye = (-cam.distance * math.cos(pitch), 0.0, cam.distance * math.sin(pitch))
    return CobotWorld(
        seen=section.seen, unseen=section.unseen, wide=section.wide, objects_min=section.objects_min,
        objects_max=section.objects_max,
        min_separation=section.min_separation, area_centre_x=section.work_area.centre_x,
        area_side=section.work_area.side, placement_margin=section.work_area.margin,
        grid_cells=section.grid_cells, wrist_angles=section.wrist_angles,
        angle_tolerance_deg=section.angle_tolerance_deg, grasp_height=section.grasp_height,
        camera=Pinhole(eye, cam.pitch_deg, cam.fov_deg, cam.size, cam.renderer), depth_near=cam.depth_near,
        depth_far=cam.depth_far,
        look=None if look is None else appearance.LookSettings(
            texture=look.texture, lighting=look.lighting, patches_max=look.patches_max,
            patch_side=tuple(look.patch_side), distractors_max=look.distractors_max,
            distractor_side=tuple(look.distractor_side), distractor_height=tuple(look.distractor_height),
            depth_noise=look.depth_noise, depth_dropout=look.depth_dropout),
        physics=None if physics is None else GraspPhysics(
            solver_iterations=physics.solver_iterations, above=physics.moves.above, down=physics.moves.down,
            close=physics.moves.close, closed_hold=physics.moves.closed_hold, lift=physics.moves.lift,
            lifted_hold=physics.moves.lifted_hold))
