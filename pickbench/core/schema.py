"""The params' schema: one frozen dataclass per section of params.yaml, each field with its type and its valid
choices or range, and the names (backbones, objects, head variants) the sections accept. config.py parses
params.yaml against it.
"""
from __future__ import annotations

import typing
from dataclasses import dataclass, field

from pickbench.core.errors import ParamsError

CNN_BACKBONES = ("resnet50", "vgg16", "vgg19", "mobilenet_v2", "densenet121", "resnext50_32x4d", "mnasnet1_0")
# The control: the same heads on the downsampled images themselves, no CNN (backbones.PixelGrid).
CONTROLS = ("pixels",)
BACKBONES = CNN_BACKBONES + CONTROLS
# cobot_grasp's fixed limits are named here, and the objects' names checked by catalogue.py, so that checking
# params imports no simulator: a stage that reads no world (features) depends on no sim code.
MAX_OBJECTS = 3  # arrays of a scene's objects are padded to this many
REWARD_RADIUS = 0.02  # eq. 3 of paper 2: R = 1 / (d + 1) within 2 cm, else 0
# Which of pybullet's renderers draws a camera's pictures (pickbench/sim/render.py): TinyRenderer on the CPU, or
# the EGL plugin (a GPU's OpenGL, or Mesa's llvmpipe). Their pixels differ: a change is a rerun.
RENDERERS = ("tiny", "egl")
# The cobot evaluation's object sets, in order: the seen set (demos and training), paper 2's kind of unseen
# objects, and the wide set of many others (cobot_grasp.wide).
COBOT_OBJECT_SETS = ("seen", "unseen", "wide")
COBOT_VARIANTS = ("paper-fixed", "paper-rotation", "projection-fixed", "projection-rotation")  # mapping-action


def choice(*values, **kw):
    return field(metadata={"choices": values}, **kw)


def object_names(**kw):
    """A list of object names, each one catalogue.py knows (a hand-made object, a pybullet_data URDF, a file)."""
    return field(metadata={"objects": True}, **kw)


def bounded(low=None, high=None, **kw):
    return field(metadata={"min": low, "max": high}, **kw)


def count_or_list(low=None, high=None, **kw):
    """A list of whole numbers in [low, high], or a count n that stands for the list 0, 1, ..., n - 1."""
    return field(metadata={"min": low, "max": high, "count": True}, **kw)


@dataclass(frozen=True)
class Camera:
    forward: float = bounded(0.0, 1.0)  # m ahead of the base centre
    height: float = bounded(0.05, 2.0)  # m above the floor
    baseline: float = bounded(0.0, 0.5)  # m between the two pinholes
    pitch_deg: float = bounded(0.0, 89.0)  # tilt down
    fov_deg: float = bounded(10.0, 170.0)
    size: int = bounded(32, 1024)  # pixels, square
    renderer: str = choice(*RENDERERS)


@dataclass(frozen=True)
class Drift:
    length: float = bounded(0.0, 1.0)  # relative sd of a step's length (and of a turn's size)
    heading_deg: float = bounded(0.0, 90.0)  # sd of a step's direction
    yaw_deg: float = bounded(0.0, 90.0)  # sd of the heading change per step


@dataclass(frozen=True)
class StopBand:
    x_min: float = bounded(0.3, 0.9)
    x_max: float = bounded(0.3, 0.9)
    y_max: float = bounded(0.0, 0.3)
    turn_beyond: float = bounded(0.0, 5.0)
    turn_above_deg: float = bounded(0.0, 90.0)

    def __post_init__(self):
        if self.x_min >= self.x_max:
            fail("guide_pick.stop_band", f"x_min ({self.x_min}) must be below x_max ({self.x_max})")


@dataclass(frozen=True)
class GuidePickWorld:
    objects: tuple[str, ...] = object_names()
    camera: Camera = field()
    step_length: float = bounded(0.01, 0.5)  # m per translation command
    turn_deg: float = bounded(1.0, 90.0)  # per turn command
    move_seconds: float = bounded(0.05, 5.0)
    drift: Drift = field()
    stop_band: StopBand = field()
    step_limit: int = bounded(1, 1000)  # motion commands before a trial is given up


@dataclass(frozen=True)
class GuidePickDemos:
    episodes: int = bounded(1, 1_000_000)
    # From the base centre; nearer than 0.45 m the object is below the camera's view.
    distance_min: float = bounded(0.45, 3.0)
    distance_max: float = bounded(0.45, 3.0)
    bearing_deg: float = bounded(0.0, 90.0)
    noise_prob: float = bounded(0.0, 1.0)  # chance of executing a random motion (the expert's is still the label)
    extra_stop_views: int = bounded(0, 100)  # more stereo pairs from poses just off the stop pose
    shard_size: int = bounded(1, 100_000)  # samples per shard

    def __post_init__(self):
        if self.distance_min > self.distance_max:
            fail("demos.guide_pick", f"distance_min ({self.distance_min}) must not exceed distance_max "
                                      f"({self.distance_max})")


@dataclass(frozen=True)
class WorkArea:
    centre_x: float = bounded(0.2, 0.8)  # m ahead of the arm's base
    side: float = bounded(0.05, 0.6)  # m, a square: the grasp grid covers it
    margin: float = bounded(0.0, 0.2)  # objects are placed at least this far inside its edges


@dataclass(frozen=True)
class RGBDCamera:
    distance: float = bounded(0.2, 3.0)  # m from the work area's centre, on the side facing the robot
    pitch_deg: float = bounded(10.0, 90.0)  # down
    fov_deg: float = bounded(10.0, 120.0)
    size: int = bounded(32, 1024)
    depth_near: float = bounded(0.05, 5.0)  # depth is handed to the trunk as 8 bits over [near, far] (m)
    depth_far: float = bounded(0.05, 5.0)
    renderer: str = choice(*RENDERERS)

    def __post_init__(self):
        if self.depth_near >= self.depth_far:
            fail("cobot_grasp.camera", f"depth_near ({self.depth_near}) must be below depth_far ({self.depth_far})")


@dataclass(frozen=True)
class CobotGraspWorld:
    seen: tuple[str, ...] = object_names()  # demonstrations, training and the seen evaluation
    unseen: tuple[str, ...] = object_names()  # the unseen evaluation only: paper 2's kind of unseen objects
    wide: tuple[str, ...] = object_names()  # the wide evaluation only: many objects of another kind (the rule:
    # tools/wide_set.py)
    objects_min: int = bounded(1, MAX_OBJECTS)
    objects_max: int = bounded(1, MAX_OBJECTS)
    min_separation: float = bounded(0.0, 0.3)  # m between object centres
    work_area: WorkArea = field()
    grid_cells: int = bounded(2, 256)  # per side of the work area
    wrist_angles: int = bounded(1, 36)  # the rotation variant's gripper yaws over half a turn
    angle_tolerance_deg: float = bounded(1.0, 90.0)  # rotation reward: closing within this of the narrowest width
    grasp_height: float = bounded(0.0, 0.1)  # m, fingertips above the table
    camera: RGBDCamera = field()

    def __post_init__(self):
        for other in ("unseen", "wide"):
            shared = sorted(set(self.seen) & set(getattr(self, other)))
            if shared:
                fail("cobot_grasp", f"the seen and {other} object sets share {', '.join(shared)}; they must not mix")
        if self.objects_min > self.objects_max:
            fail("cobot_grasp", f"objects_min ({self.objects_min}) must not exceed objects_max ({self.objects_max})")
        cell = self.work_area.side / self.grid_cells
        if cell * 2 ** 0.5 / 2 > REWARD_RADIUS:
            fail("cobot_grasp.grid_cells", f"{self.grid_cells} cells over {self.work_area.side} m are "
                  f"{100 * cell:.1f} cm wide: a point can lie over 2 cm (eq. 3's reward radius) from every cell "
                  f"centre; use at least {int(self.work_area.side / (REWARD_RADIUS * 2 ** 0.5)) + 1} cells")


@dataclass(frozen=True)
class SceneLook:
    """cobot_grasp_hard's nuisances (tasks/cobot_grasp/appearance.py); each can be turned off."""

    texture: bool  # a procedural pattern on the table top instead of one colour
    lighting: bool  # a random light direction, colour and shares, shadows or not
    patches_max: int = bounded(0, 20)  # flat, visual-only distractor patches per scene, 0 to this many
    patch_side: tuple[float, ...] = bounded(0.005, 0.3)  # m, [low, high]: each patch side drawn in this range
    distractors_max: int = bounded(0, 10)  # solid distractor boxes per scene, 0 to this many
    distractor_side: tuple[float, ...] = bounded(0.09, 0.3)  # m, [low, high]: wider than the gripper's 8 cm
    distractor_height: tuple[float, ...] = bounded(0.005, 0.15)  # m, [low, high]
    depth_noise: float = bounded(0.0, 0.1)  # m, the sd of the Gaussian added to every depth pixel
    depth_dropout: float = bounded(0.0, 0.5)  # share of depth pixels lost (read as depth_far)

    def __post_init__(self):
        for name in ("patch_side", "distractor_side", "distractor_height"):
            value = getattr(self, name)
            if len(value) != 2 or value[0] > value[1]:
                fail(f"cobot_grasp_hard.look.{name}", f"expected [low, high] with low <= high, got {list(value)}")


@dataclass(frozen=True)
class CobotGraspHard:
    world: CobotGraspWorld = field()  # conf/cobot_grasp_hard.yaml: the cobot_grasp section itself
    look: SceneLook = field()

    def __post_init__(self):
        if self.world.camera.renderer == "egl" and self.look.lighting:
            fail("cobot_grasp_hard", "its world's camera.renderer is egl (the world follows cobot_grasp's), and "
                 "the EGL renderer draws only a light's direction, not the colours, shares and shadows that "
                 "look.lighting draws: set cobot_grasp.camera.renderer: tiny, or cobot_grasp_hard.look.lighting: "
                 "false")


@dataclass(frozen=True)
class GraspMoves:
    """Seconds of each move of a cobot grasp (tasks/cobot_grasp/world.py), in order."""

    above: float = bounded(0.05, 10.0)  # to 12 cm over the grasp point, gripper open
    down: float = bounded(0.05, 10.0)  # down to grasp height
    close: float = bounded(0.05, 10.0)  # the gripper closes
    closed_hold: float = bounded(0.05, 10.0)  # still, before checking that the fingers touch an object
    lift: float = bounded(0.05, 10.0)  # up 15 cm
    # Still, aloft, before success is judged: long enough that an object the fingers do not hold falls clear of
    # the 5 cm rise.
    lifted_hold: float = bounded(0.25, 10.0)


@dataclass(frozen=True)
class CobotGraspPhysics:
    """How the cobot's grasps are carried out: read by the demos' oracle check, the evaluations, the report (the
    lifted hold) and make bench, never by training."""

    solver_iterations: int = bounded(10, 1000)  # pybullet's numSolverIterations while grasping
    moves: GraspMoves = field()


@dataclass(frozen=True)
class CobotGraspDemos:
    episodes: int = bounded(1, 1_000_000)  # scenes, each rendered once and grasped once by the oracle
    shard_size: int = bounded(1, 100_000)


@dataclass(frozen=True)
class Demos:
    guide_pick: GuidePickDemos = field()
    cobot_grasp: CobotGraspDemos = field()


@dataclass(frozen=True)
class Features:
    layer: str = choice("final", "stride16")
    batch_size: int = bounded(1, 1024)
    precision: str = choice("auto", "fp32", "bf16")  # auto: bf16 where the CPU has native bf16, else fp32
    scale_images: int = bounded(1, 100_000)  # images whose channel statistics set the float16 scale
    compile: bool = field()  # torch.compile with frozen weights
    trunk_batch: int = bounded(0, 1024)  # images per trunk pass (the compiled shape); 0: chosen by the device
    device: str = choice("auto", "cpu", "cuda")  # the trunks': auto is cuda where torch sees a GPU, else cpu


@dataclass(frozen=True)
class Backbone:
    weights: str = choice("auto", "imagenet", "random")
    # Random weights: which seeded draw of them (0, the committed one); another measures what the draw adds.
    trunk_seed: int = bounded(0, 2**31 - 1)


@dataclass(frozen=True)
class GuidePickTrain:
    pick_head: str = choice("paper", "projection")
    target_range: str = choice("train", "limits")  # eq. 1's A_min, A_max: training targets' range or joint limits
    test_fraction: float = bounded(0.05, 0.5)  # episodes held out for the test metrics
    val_fraction: float = bounded(0.05, 0.5)  # episodes held out for early stopping
    batch_size: int = bounded(1, 4096)
    lr: float = bounded(1e-7, 1.0)
    weight_decay: float = bounded(0.0, 1.0)
    guide_epochs: int = bounded(1, 10_000)
    pick_epochs: int = bounded(1, 10_000)
    patience: int = bounded(1, 10_000)  # epochs without improvement before early stopping
    grid_cell: float = bounded(0.005, 0.05)  # projection head: m per floor cell
    yaw_bins: int = bounded(1, 180)  # projection head: grasp yaw classes over half a turn
    width: int = bounded(4, 512)  # projection head: channels of its convolutions
    precision: str = choice("auto", "fp32", "bf16")  # projection head's training forward; auto: bf16 where native


@dataclass(frozen=True)
class CobotGraspTrain:
    mapping: str = choice("paper", "projection")  # the evaluated head: paper (the output CNN learns where
    action: str = choice("fixed", "rotation")  # cells are) or projection; fixed wrist (paper) or wrist angles
    heads: tuple[str, ...] = choice(*COBOT_VARIANTS)  # mapping-action variants trained (and evaluated) beside it
    val_fraction: float = bounded(0.05, 0.5)  # scenes held out for the accuracy curve
    session1_episodes: int = bounded(1, 1_000_000)  # from scratch, one grasp per episode
    session2_episodes: int = bounded(1, 1_000_000)  # demonstration through reward shaping
    batch_size: int = bounded(1, 4096)  # session 2's replay batch
    epsilon_start: float = bounded(0.0, 1.0)
    epsilon_end: float = bounded(0.0, 1.0)
    epsilon_decay: float = bounded(1.0, 1e6)  # episodes
    alpha: float = bounded(0.0, 1.0)  # the Q update's learning rate
    gamma: float = bounded(0.0, 0.999)
    lr: float = bounded(1e-7, 1.0)
    weight_decay: float = bounded(0.0, 1.0)
    positive_weight: float = bounded(1.0, 1000.0)  # Huber weight of cells with reward (few of a map's cells)
    width: int = bounded(4, 512)  # channels of the output CNN
    precision: str = choice("auto", "fp32", "bf16")  # the output CNN's training forward; auto: bf16 where native
    accuracy_every: int = bounded(1, 1_000_000)  # episodes between accuracy measurements
    accuracy_attempts: int = bounded(1, 100_000)  # held-out scenes per measurement

    def __post_init__(self):
        if f"{self.mapping}-{self.action}" not in self.heads:
            fail("train.cobot_grasp.heads", f"must include the evaluated head {self.mapping}-{self.action} "
                                             f"(mapping-action); it lists {', '.join(self.heads)}")
        if self.epsilon_end > self.epsilon_start:
            fail("train.cobot_grasp", f"epsilon_end ({self.epsilon_end}) must not exceed epsilon_start "
                                       f"({self.epsilon_start})")


@dataclass(frozen=True)
class Train:
    # Every pair's heads are trained once per seed, on the same features; each seed's head runs trials of its own
    # (the same for every backbone). A count n means seeds 0 .. n - 1.
    seeds: tuple[int, ...] = count_or_list(0, 2**31 - 1)
    device: str = choice("auto", "cpu", "cuda")  # the heads' training: auto is cuda where torch sees a GPU, else cpu
    guide_pick: GuidePickTrain = field()
    cobot_grasp: CobotGraspTrain = field()

    def __post_init__(self):
        if len(set(self.seeds)) != len(self.seeds):
            fail("train.seeds", f"lists a seed twice: {list(self.seeds)}")


@dataclass(frozen=True)
class GuidePickEvaluate:
    distances: tuple[float, ...] = bounded(0.45, 3.0)
    trials_per_distance: int = bounded(1, 100_000)  # per training seed
    bearing_deg: float = bounded(0.0, 90.0)
    drift_scale: float = bounded(0.0, 10.0)  # multiplies guide_pick.drift in the trials only (the drift sweep)


@dataclass(frozen=True)
class CobotGraspEvaluate:  # scenes per training seed
    seen_episodes: int = bounded(1, 1_000_000)
    unseen_episodes: int = bounded(1, 1_000_000)
    wide_episodes: int = bounded(1, 1_000_000)


@dataclass(frozen=True)
class Evaluate:
    seed: int = bounded(0, 2**31 - 1)  # seeds the trials; kept apart from the demonstrations' seeds
    guide_pick: GuidePickEvaluate = field()
    cobot_grasp: CobotGraspEvaluate = field()


@dataclass(frozen=True)
class Report:
    decimals: int = bounded(0, 4)


SECTIONS = {
    "seed": int,
    "profile": str,
    "guide_pick": GuidePickWorld,
    "cobot_grasp": CobotGraspWorld,
    "cobot_grasp_hard": CobotGraspHard,
    "cobot_grasp_physics": CobotGraspPhysics,
    "demos": Demos,
    "features": Features,
    "train": Train,
    "evaluate": Evaluate,
    "report": Report,
    "backbones": dict,
}


def fail(key: str, message: str) -> typing.NoReturn:
    raise ParamsError(f"params: {key}: {message}")
