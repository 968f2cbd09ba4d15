"""The xArm6 with its two-finger gripper: loading, a software mimic for the gripper linkage, IK, motion.

Facts this file rests on (GUIDE §8, measured in pybullet 3.2.7): joint 0 is fixed, the arm joints are 1-6,
link 7 is the gripper base (the end effector), joints 8 and 11 drive the fingers and 9, 10, 12, 13 follow
them. pybullet ignores the URDF's mimic tags, so the followers are commanded to the drives' angles before
every physics step; the knuckle links get no collisions so that the open linkage cannot jam.
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

import numpy as np
import pybullet as p

from pickbench.core import store
from pickbench.core.catalogue import data_path
from pickbench.sim.camera import Pinhole
from pickbench.sim.world import connect, disconnect, eased_fractions, seconds_to_steps

URDF = "xarm/xarm6_with_gripper.urdf"
PACKAGES = {"package://xarm_description/": "xarm/xarm_description/", "package://xarm_gripper/": "xarm/xarm_gripper/"}
ARM_JOINTS = (1, 2, 3, 4, 5, 6)
EE_LINK = 7
DRIVES = (8, 11)
FOLLOWERS = {9: 8, 10: 8, 12: 11, 13: 11}
KNUCKLES = (8, 10, 11, 13)
FINGERS = (9, 12)
GRIPPER_OPEN = 0.0
GRIPPER_CLOSED = 0.85
# Fingertips hang this far below link 7 (0.165 m open, 0.178 m closed): where a grasp puts link 7.
FINGERTIP_DEPTH = 0.170
ARM_FORCE = 150.0
GRIPPER_FORCE = 20.0
# An IK answer counts as reaching its pose within these (a looser one is "unreachable").
IK_POSITION_TOLERANCE = 0.005
IK_ANGLE_TOLERANCE = math.radians(2.0)
SELF_OVERLAP = 0.002  # m: links overlapping more than this are in self-collision
TOP_DOWN_ROLL = math.pi  # euler (pi, 0, yaw): the gripper points down, fingers close along yaw + 90 deg
LINKS = ("link_base", "link1", "link2", "link3", "link4", "link5", "link6", "xarm_gripper_base_link",
         "left_outer_knuckle", "left_finger", "left_inner_knuckle", "right_outer_knuckle", "right_finger",
         "right_inner_knuckle")  # link i is the child of joint i
# links_in_view widens each camera's field of view by this much: an arm held at a pose strays from it by
# millimetres (its motors hold it), and the widened view keeps a wide margin beyond that.
VIEW_MARGIN_DEG = 10.0


def top_down(yaw: float) -> tuple[float, float, float, float]:
    return p.getQuaternionFromEuler((TOP_DOWN_ROLL, 0.0, yaw))


def _hull_stl(client: int, mesh: str) -> bytes:
    """The convex hull pybullet makes of a mesh as a collision shape, as a binary STL (its vertices, fanned
    into triangles: a convex shape is the hull of its points, whatever the triangles)."""
    body = p.createMultiBody(0.0, p.createCollisionShape(p.GEOM_MESH, fileName=mesh, physicsClientId=client),
                             physicsClientId=client)
    points = np.asarray(p.getMeshData(body, -1, physicsClientId=client)[1], np.float32)
    record = [("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")]  # binary STL's triangle
    triangles = np.zeros(len(points) - 2, dtype=record)
    triangles["corners"] = np.stack([np.repeat(points[:1], len(points) - 2, 0), points[1:-1], points[2:]], 1)
    return bytes(80) + np.uint32(len(triangles)).tobytes() + triangles.tobytes()


@cache
def _hull_key() -> str:
    """What the folder's files are made from: this file, the pybullet install and its data."""
    return hashlib.sha256(Path(__file__).read_bytes() + metadata.version("pybullet").encode()
                          + data_path(URDF).encode()).hexdigest()[:16]


def _hull_folder() -> Path:
    """The temporary folder of this file's hulls and URDFs for this pybullet install and user, named by them:
    every process of the user shares it, so that none leaves one behind (a folder a process, removed at exit,
    outlived every worker stopped at the end of a pool); an edit of this file or another pybullet makes a new
    one (the old ones stay, 100 KB each)."""
    return store.user_temp_folder(f"pickbench-xarm-{_hull_key()}")


def _with_hulls(folder: Path) -> tuple[str, dict[str, str]]:
    """pybullet_data's xArm URDF text with each STL collision mesh replaced by its hull in `folder` and every
    path absolute, and {hull file name: the mesh it is made from}."""
    def in_data(name: str) -> str:
        for package, path in PACKAGES.items():
            name = name.replace(package, data_path(path))
        return name

    hulls: dict[str, str] = {}

    def collision(match) -> str:
        block = match.group(0)
        mesh = re.search(r'filename="([^"]+)"', block).group(1)
        if not mesh.lower().endswith(".stl"):
            return block
        hulls[f"{Path(mesh).stem}_hull.stl"] = in_data(mesh)
        return block.replace(mesh, str(folder / f"{Path(mesh).stem}_hull.stl"))

    urdf = re.sub(r"<collision>.*?</collision>", collision, Path(data_path(URDF)).read_text(encoding="utf-8"), flags=re.S)
    return in_data(urdf), hulls


def _kept_visuals(visuals: bool | frozenset[str]) -> frozenset[str]:
    """The links that keep their visual shapes: all (True), none (False), or those named."""
    kept = frozenset(LINKS if visuals is True else visuals or ())
    if kept - set(LINKS):
        raise ValueError(f"unknown xArm links {sorted(kept - set(LINKS))}; valid: {', '.join(LINKS)}")
    return kept


def _urdf_name(kept: frozenset[str]) -> str:
    if kept == frozenset(LINKS):
        return "xarm6_with_gripper_hulls.urdf"
    if not kept:
        return "xarm6_with_gripper_hulls_no_visuals.urdf"
    return f"xarm6_with_gripper_hulls_visuals_{'-'.join(sorted(kept))}.urdf"


@cache
def _files(folder: Path, kept: frozenset[str]) -> tuple[dict[str, str], str, bytes]:
    """The folder's files for one variant: {hull file name: the mesh it is made from}, the URDF's file name
    and its bytes, with the visual shapes of the links in `kept` only."""
    urdf, hulls = _with_hulls(folder)

    def link(match) -> str:
        block = match.group(0)
        return block if match.group(1) in kept else re.sub(r"<visual>.*?</visual>", "", block, flags=re.S)

    urdf = re.sub(r'<link name="([^"]+)">.*?</link>', link, urdf, flags=re.S)
    return hulls, _urdf_name(kept), urdf.encode()


def urdf_path(visuals: bool | frozenset[str] = True) -> str:
    """pybullet_data's xArm URDF with each STL collision mesh replaced by its convex hull; without its visual
    shapes too where `visuals` is False, for a scene that is never rendered, or with those of the links it
    names only (a set of LINKS: those links_in_view finds, for a camera that sees only part of the arm). The
    first process to need a file writes it into _hull_folder, for every later one.

    pybullet collides with a moving link's mesh as its convex hull, and builds that hull from the whole mesh on
    every load: the gripper base's 24,000 triangles alone took 44 ms, about half the xArm's load, paid at every
    scene rebuild. The hull of the hull is the same shape to within 0.02 mm (pybullet's hull rounds its
    vertices to a grid). Of the 44 ms a load then takes, parsing the visual meshes for the renderer is 37:
    a scene rebuilt only to be grasped skips them (no visual shape takes part in the physics), and a scene
    rendered loads only those of the links that can show: a link without them is drawn as its collision hull,
    so a link is left out only where neither shows."""
    folder = _hull_folder()
    client = None
    # Checked at every call (0.1 ms against a load's 30 ms or more): a file missing (never written, or
    # taken by a cleaner of old temporary files while a long stage runs) is written again before the load.
    # Writers racing write the same bytes.
    hulls, name, urdf = _files(folder, _kept_visuals(visuals))
    try:
        for hull, mesh in hulls.items():
            if not (folder / hull).exists():
                client = p.connect(p.DIRECT) if client is None else client
                store.write_shared_file(folder / hull, _hull_stl(client, mesh))
        store.write_shared_file(folder / name, urdf)
    finally:
        if client is not None:
            p.disconnect(client)
    return str(folder / name)


def links_in_view(place_arm, views) -> frozenset[str]:
    """The names of the arm's links any part of which lies in one of `views` ((Pinhole, base position, base yaw)
    each, the frame Pinhole.view takes), drawn with its visual meshes or without them (as its collision hull),
    hidden behind something or not. `place_arm(client, visuals)` builds the world of one such drawing in a new
    client and returns the arm's body id.

    Each view is rendered with its field of view widened by VIEW_MARGIN_DEG, at twice its resolution, and
    whatever shows is made transparent and the view rendered again, until nothing shows: a link that stays
    out of every view draws no pixel in it whatever else is drawn, so its visual meshes can be left out of a
    scene rendered from those views at that pose, in a light that casts no shadows (TinyRenderer's default:
    an out-of-view link casts its shadow into view)."""
    seen: set[str] = set()
    for visuals in (True, False):
        for camera, base_position, base_yaw in views:
            wide = Pinhole(camera.eye, camera.pitch_deg, min(camera.fov_deg + VIEW_MARGIN_DEG, 179.0), 2 * camera.size)
            client = connect()  # a world a view: what one view made transparent shows in the next
            try:
                arm = place_arm(client, visuals)
                hidden: set[tuple[int, int]] = set()
                while True:
                    bodies, links = wide.segmentation(client, base_position, base_yaw)
                    shown = set(zip(bodies[bodies >= 0].tolist(), links[bodies >= 0].tolist()))
                    if not shown:
                        break
                    if shown <= hidden:
                        raise RuntimeError(f"pybullet still draws the (body, link) pairs {sorted(shown)} made "
                                           f"transparent, so the xArm's links in view cannot be told")
                    seen.update(p.getJointInfo(arm, link, physicsClientId=client)[12].decode()
                                for body, link in shown if body == arm and link >= 0)
                    for body, link in shown:
                        p.changeVisualShape(body, link, rgbaColor=(1, 1, 1, 0), physicsClientId=client)
                    hidden |= shown
            finally:
                disconnect(client)
    return frozenset(seen)


def load(client: int, position, orientation=(0, 0, 0, 1), visuals: bool | frozenset[str] = True) -> int:
    """Load the arm on a fixed base, with the gripper set up as measured to grasp (with the visual shapes that
    `visuals` asks for: see urdf_path)."""
    arm = p.loadURDF(urdf_path(visuals), position, orientation, useFixedBase=True,
                     flags=p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT, physicsClientId=client)
    for link in KNUCKLES:
        p.setCollisionFilterGroupMask(arm, link, 0, 0, physicsClientId=client)
    for link in FINGERS:
        p.changeDynamics(arm, link, lateralFriction=3.0, frictionAnchor=1, physicsClientId=client)
    return arm


def movable_joints(client: int, arm: int) -> list[int]:
    return [j for j in range(p.getNumJoints(arm, physicsClientId=client))
            if p.getJointInfo(arm, j, physicsClientId=client)[2] != p.JOINT_FIXED]


class Arm:
    """One xArm in a physics world: joint motion and the gripper, stepped by physics."""

    def __init__(self, client: int, arm: int, on_step=None):
        self.client = client
        self.id = arm
        # Called before every physics step (the mobile base moves its kinematic body there).
        self.on_step = on_step

    def arm_angles(self) -> np.ndarray:
        return np.array([p.getJointState(self.id, j, physicsClientId=self.client)[0] for j in ARM_JOINTS])

    def reset_arm(self, angles) -> None:
        for j, a in zip(ARM_JOINTS, angles):
            p.resetJointState(self.id, j, float(a), physicsClientId=self.client)
        for j in DRIVES + tuple(FOLLOWERS):
            p.resetJointState(self.id, j, GRIPPER_OPEN, physicsClientId=self.client)
        self._command(angles, GRIPPER_OPEN)

    def _command(self, angles, gripper: float) -> None:
        p.setJointMotorControlArray(self.id, ARM_JOINTS, p.POSITION_CONTROL, targetPositions=list(angles),
                                    forces=[ARM_FORCE] * 6, physicsClientId=self.client)
        p.setJointMotorControlArray(self.id, DRIVES, p.POSITION_CONTROL, targetPositions=[gripper] * 2,
                                    forces=[GRIPPER_FORCE] * 2, physicsClientId=self.client)

    def step(self) -> None:
        """One physics step, with the gripper's followers commanded to their drives' angles first."""
        if self.on_step is not None:
            self.on_step()
        drive = {j: p.getJointState(self.id, j, physicsClientId=self.client)[0] for j in DRIVES}
        followers = list(FOLLOWERS)
        p.setJointMotorControlArray(self.id, followers, p.POSITION_CONTROL,
                                    targetPositions=[drive[FOLLOWERS[j]] for j in followers],
                                    forces=[GRIPPER_FORCE] * len(followers), physicsClientId=self.client)
        p.stepSimulation(physicsClientId=self.client)

    def hold(self, seconds: float) -> None:
        for _ in range(seconds_to_steps(seconds)):
            self.step()

    def move(self, angles, gripper: float, seconds: float) -> None:
        """Move the arm joints and the gripper drive along a smooth joint-space path, by physics."""
        start = self.arm_angles()
        start_grip = p.getJointState(self.id, DRIVES[0], physicsClientId=self.client)[0]
        angles = np.asarray(angles, dtype=float)
        for s in eased_fractions(seconds):
            self._command(start + s * (angles - start), start_grip + s * (gripper - start_grip))
            self.step()

    def touching(self, body: int) -> set[int]:
        """The finger links (9, 12) in contact with a body."""
        return {link for link in FINGERS
                if p.getContactPoints(self.id, body, linkIndexA=link, physicsClientId=self.client)}


@dataclass
class IKResult:
    angles: np.ndarray  # the six arm joints
    error: float  # metres between the reached and the asked link-7 position
    angle_error: float  # radians between the reached and the asked orientation

    @property
    def ok(self) -> bool:
        return self.error <= IK_POSITION_TOLERANCE and self.angle_error <= IK_ANGLE_TOLERANCE


class Kinematics:
    """A kinematic copy of the arm in its own DIRECT client, for IK and forward kinematics.

    The copy stands where the arm stands in its robot's frame, so targets are given in that frame.
    """

    def __init__(self, base_position, base_orientation=(0, 0, 0, 1)):
        self.client = p.connect(p.DIRECT)
        self.id = p.loadURDF(urdf_path(visuals=False), base_position, base_orientation, useFixedBase=True,
                             physicsClientId=self.client)
        self.joints = movable_joints(self.client, self.id)
        self.lower = np.array([p.getJointInfo(self.id, j, physicsClientId=self.client)[8] for j in ARM_JOINTS])
        self.upper = np.array([p.getJointInfo(self.id, j, physicsClientId=self.client)[9] for j in ARM_JOINTS])
        parent = {j: p.getJointInfo(self.id, j, physicsClientId=self.client)[16]
                  for j in range(p.getNumJoints(self.id, physicsClientId=self.client))}
        # Link pairs that can only meet when the arm folds into itself: not a link and its parent, not two
        # gripper links, no collision-free knuckle (pybullet reports no contacts within one body here).
        self.self_pairs = [(a, b) for a in range(-1, EE_LINK) for b in range(a + 2, len(parent))
                           if b not in KNUCKLES and parent[b] != a]

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def _set(self, angles) -> None:
        for j, a in zip(ARM_JOINTS, angles):
            p.resetJointState(self.id, j, float(a), physicsClientId=self.client)

    def forward(self, angles) -> tuple[np.ndarray, np.ndarray]:
        """Link 7's position and orientation (quaternion) for six arm joint angles."""
        self._set(angles)
        state = p.getLinkState(self.id, EE_LINK, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(state[4]), np.array(state[5])

    def self_collision(self, angles) -> bool:
        """Whether six arm joint angles put the arm into itself (two of its links overlap by over SELF_OVERLAP)."""
        self._set(angles)
        for a, b in self.self_pairs:
            points = p.getClosestPoints(self.id, self.id, 0.0, linkIndexA=a, linkIndexB=b, physicsClientId=self.client)
            if points and min(q[8] for q in points) < -SELF_OVERLAP:
                return True
        return False

    def inverse(self, position, orientation, seed, max_solves: int = 40, tolerance: float = 1e-4) -> IKResult:
        """Joint angles that put link 7 at a pose: re-solved from the previous answer until it converges.

        One call of pybullet's solver leaves centimetres of error; re-solving from its own answer a few times
        (up to 40 for large wrist turns) brings it under 0.1 mm (GUIDE §8).
        """
        position = np.asarray(position, dtype=float)
        angles = np.asarray(seed, dtype=float)
        best = None
        for _ in range(max_solves):
            self._set(angles)
            solution = p.calculateInverseKinematics(self.id, EE_LINK, position.tolist(), list(orientation),
                                                    maxNumIterations=200, residualThreshold=1e-6,
                                                    physicsClientId=self.client)
            by_joint = dict(zip(self.joints, solution))
            angles = np.clip(np.array([by_joint[j] for j in ARM_JOINTS]), self.lower, self.upper)
            reached, reached_orn = self.forward(angles)
            error = float(np.linalg.norm(reached - position))
            dot = abs(float(np.dot(reached_orn, np.asarray(orientation))))
            angle_error = 2.0 * math.acos(min(1.0, dot))
            if best is None or error < best.error:
                best = IKResult(angles.copy(), error, angle_error)
            if error < tolerance:
                break
        return best
