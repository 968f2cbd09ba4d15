"""Whether an object can be grasped at all by the cobot's gripper from above: tried in physics, not listed by
hand, and cached. check_params refuses an object set with an object that fails, with the reason.

An object is tried alone in a plain cobot_grasp scene, TRIES times, each at a position and yaw of its own drawn
from its own stream: the oracle's grasp (the demos' own: at the object's centre, across its narrowest width)
must lift and hold it in at least LIFTS_NEEDED of the tries, and once settled it must stand still. The tries
use the world's geometry (table, work area, grasp height) and a grasp physics of their own, TRIAL_PHYSICS, not
the params' cobot_grasp_physics: an experiment with faster or coarser grasps measures what they cost on every
object, and does not change which objects are valid.
"""
from __future__ import annotations

import functools
import hashlib
import json
import re
from dataclasses import asdict, dataclass, replace
from importlib import metadata
from pathlib import Path

import numpy as np

from pickbench.core import catalogue, seeding, store
from pickbench.core.errors import ParamsError
from pickbench.core.pool import WorkerPool
from pickbench.core.progress import Progress
from pickbench.sim import objects
from pickbench.tasks.cobot_grasp.world import CobotScene, CobotWorld, GraspPhysics, oracle_yaw, world_settings

TRIES = 8
LIFTS_NEEDED = 7  # of TRIES: the screwdriver, paper 2's unseen object, lifts in 7
STILL_SECONDS = 1.0  # after the scene has settled, the object must move less than STILL_DISTANCE in this time
STILL_DISTANCE = 0.01  # m
STAGE = "graspable"
# The committed results' grasp (conf/cobot_grasp_physics.yaml as of this file), fixed here.
TRIAL_PHYSICS = GraspPhysics(solver_iterations=50, above=0.8, down=0.6, close=1.0, closed_hold=0.25, lift=1.0,
                             lifted_hold=1.0)
# The files whose code decides a trial: an edit of one makes a new cache key.
CODE = [Path(__file__), Path(objects.__file__), Path(objects.__file__).with_name("xarm.py"),
        Path(__file__).with_name("world.py")]


@dataclass(frozen=True)
class Graspability:
    name: str
    lifts: int  # of TRIES
    outcomes: dict  # the oracle's outcome counts by reason
    moved: float  # m, the most the object moved in STILL_SECONDS after a settle

    @property
    def problem(self) -> str | None:
        """Why the object cannot be used (what failed, in words), or None."""
        problems = []
        if self.lifts < LIFTS_NEEDED:
            failures = ", ".join(f"{reason} {n}" for reason, n in sorted(self.outcomes.items()) if reason != "success")
            problems.append(f"the oracle's grasp from above lifted it in only {self.lifts} of {TRIES} tries "
                            f"({failures}); {LIFTS_NEEDED} are needed")
        if self.moved >= STILL_DISTANCE:
            problems.append(f"it does not stand still on the table: it moved {100 * self.moved:.1f} cm in "
                            f"{STILL_SECONDS:g} s after settling")
        return ", and ".join(problems) or None


def _files_of(urdf: str) -> list[Path]:
    """A URDF and the mesh files it names, for the cache key."""
    path = Path(urdf)
    named = re.findall(r'filename="([^"]+)"', path.read_text(errors="replace"))
    return [path] + sorted({path.parent / name for name in named if (path.parent / name).is_file()})


def _key(name: str, world: CobotWorld) -> str:
    kind = catalogue.kind(name)
    parts = [name, repr(kind), metadata.version("pybullet"), repr(world.grasp_height), repr(world.physics),
             repr((world.area_centre_x, world.area_side, world.placement_margin))]
    digest = hashlib.sha256("\n".join(parts).encode())
    digest.update(_code_digest())
    for path in _files_of(kind.urdf) if kind.urdf else []:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:24]


@functools.cache
def _code_digest() -> bytes:
    """The digest of the CODE files, read once per process."""
    return hashlib.sha256(b"".join(path.read_bytes() for path in CODE)).digest()


def trial_world(world) -> CobotWorld:
    """The world objects are tried in: the typed cobot_grasp section's (schema.CobotGraspWorld) with
    TRIAL_PHYSICS."""
    return replace(world_settings(world), physics=TRIAL_PHYSICS)


def alone(name: str, world: CobotWorld) -> CobotWorld:
    """`world` with `name` as its one object, one to a scene, on the plain table."""
    return replace(world, seen=(name,), objects_min=1, objects_max=1, look=None)


def oracle_outcomes(scene: CobotScene, name: str, tries: range, stream: str = STAGE) -> dict[str, int]:
    """The oracle's grasp of `name` (the demos' own: at its centre, across its narrowest width) in `scene` (of
    alone's world), once for each k of `tries`, each right after a scene drawn from (0, stream, name, k) has
    settled: the outcomes' counts by reason."""
    outcomes: dict[str, int] = {}
    for k in tries:
        state = scene.reset(seeding.rng(0, stream, name, k), (name,), visuals=False)
        x, y, _ = state["centres"][0]
        yaw = oracle_yaw(float(state["narrow_yaws"][0]), float(state["symmetries"][0]))
        reason = scene.grasp(float(x), float(y), yaw).reason
        outcomes[reason] = outcomes.get(reason, 0) + 1
    return outcomes


def _try(name: str, world: CobotWorld) -> Graspability:
    scene = CobotScene(alone(name, world))
    try:
        outcomes = oracle_outcomes(scene, name, range(TRIES))
        state = scene.reset(seeding.rng(0, STAGE, name, 0), (name,), visuals=False)
        scene.arm.hold(STILL_SECONDS)
        moved = float(np.linalg.norm(objects.centre(scene.client, scene.bodies[0]) - state["centres"][0]))
    finally:
        scene.close()
    return Graspability(name, outcomes.get("success", 0), dict(sorted(outcomes.items())), round(moved, 4))


def _cache_path(name: str, world: CobotWorld) -> Path:
    """Where `name`'s trial in `world` is kept: the user's temporary folder (as xarm's hulls), named by
    everything the trial depends on, so that one made with other code, files or settings is never read."""
    return store.user_temp_folder("pickbench-graspable") / f"{_key(name, world)}.json"


def _tried(name: str) -> Graspability:
    found = _try(name, _world)
    store.write_shared_file(_cache_path(name, _world), json.dumps(asdict(found)).encode())
    return found


_world: CobotWorld | None = None


def _init_worker(world: CobotWorld) -> None:
    global _world
    _world = world


def graspabilities(names, world: CobotWorld) -> dict[str, Graspability]:
    """Each of `names` tried in `world` (trial_world's): from the cache where it has been
    tried before, else in worker processes (a progress bar: about 3 s an object on one core)."""
    names = list(dict.fromkeys(names))
    paths = {name: _cache_path(name, world) for name in names}
    found = {name: Graspability(**json.loads(path.read_text())) for name, path in paths.items() if path.exists()}
    missing = [name for name in names if name not in found]
    if missing:
        with WorkerPool(_init_worker, (world,), "check_params (graspable objects)", most=len(missing)) as workers:
            found |= dict(zip(missing, Progress(workers.map(_tried, missing), total=len(missing),
                                                desc="graspable objects", unit="object")))
    return {name: found[name] for name in names}


def check(params) -> None:
    """Refuse, with the reason, any object of the params' object sets that cannot be grasped: cobot_grasp's seen,
    unseen and wide sets (cobot_grasp_hard's world's too) and guide_pick's objects, all tried in cobot_grasp's
    trial_world (the same xArm gripper, from above). `params`: the loaded sections guide_pick, cobot_grasp and
    cobot_grasp_hard."""
    sets = {"guide_pick.objects": params.guide_pick.objects}
    for section, world in (("cobot_grasp", params.cobot_grasp),
                           ("cobot_grasp_hard.world", params.cobot_grasp_hard.world)):
        sets |= {f"{section}.{name}": getattr(world, name) for name in ("seen", "unseen", "wide")}
    names = [name for listed in sets.values() for name in listed]
    found = graspabilities(names, trial_world(params.cobot_grasp))
    refused = [f"{name} ({', '.join(key for key, listed in sets.items() if name in listed)}): {found[name].problem}"
               for name in found if found[name].problem]
    if refused:
        raise ParamsError("params: objects that cannot be grasped, tried in cobot_grasp's world (see "
                          "pickbench/tasks/cobot_grasp/graspable.py): " + "; ".join(refused) + ". Take them out "
                          "of their sets.")
