"""Closed-loop guide_pick trials: the policy sees only the stereo pair; physics judges the pick.

Each trial draws from its own generator (seeded by evaluate.seed and its index), so results do not depend on
the order or the number of processes. At the stop pose every picking head is tried from the same physical
state (pybullet saveState / restoreState), so the heads are compared on identical trials.
"""
from __future__ import annotations

import time

import pybullet as p
from tqdm import tqdm

from pickbench import seeding, stats
from pickbench.features import PairEncoder
from pickbench.policy import PICK_HEADS, GuidePickPolicy
from pickbench.sim.guide_pick import GuidePickScene, WorldSettings

STAGE, TASK = "evaluate", "guide_pick"


def run_trial(scene: GuidePickScene, policy: GuidePickPolicy, encoder: PairEncoder, rng, distance: float,
              bearing_deg: float, heads: tuple[str, ...]) -> dict:
    """One trial from `distance`; returns the drawn set-up, the steps and each head's outcome ('success' or a
    failure reason: collision, lost_view, step_limit, stopped_out_of_reach, unreachable, missed, dropped)."""
    drawn = scene.reset(rng, distance, bearing_deg)
    steps = 0
    while True:
        maps = encoder(scene.observe()[None])
        motion = policy.motion(maps)
        if motion == "stop":
            break
        if steps >= scene.settings.step_limit:
            reason = "step_limit" if scene.object_in_view() else "lost_view"
            return {**drawn, "steps": steps, "outcomes": {h: reason for h in heads}}
        scene.drive(motion, rng)
        steps += 1
        if scene.collided:
            return {**drawn, "steps": steps, "outcomes": {h: "collision" for h in heads}}
    if not scene.object_in_reach():
        return {**drawn, "steps": steps, "outcomes": {h: "stopped_out_of_reach" for h in heads}}
    outcomes = {}
    state = p.saveState(physicsClientId=scene.client)
    for head in heads:
        # Restored before every head, the first included, so that no head starts from a fresher state.
        p.restoreState(state, physicsClientId=scene.client)
        angles, reached = policy.grasp_angles(maps, head)
        outcomes[head] = scene.pick(angles).reason if reached else "unreachable"
    p.removeState(state, physicsClientId=scene.client)
    return {**drawn, "steps": steps, "outcomes": outcomes}


def distance_key(distance: float) -> str:
    """The metrics' key of an initial distance: "0.5", "1.0", "0.75"."""
    return repr(float(distance))


def _summary(rows: list[dict], head: str, distances) -> dict:
    outcomes = [r["outcomes"][head] for r in rows]
    failures: dict[str, int] = {}
    for o in outcomes:
        if o != "success":
            failures[o] = failures.get(o, 0) + 1
    by_distance = {}
    for d in distances:
        at = [r["outcomes"][head] == "success" for r in rows if r["distance"] == d]
        by_distance[distance_key(d)] = stats.rate(sum(at), len(at))
    by_object = {}
    for name in sorted({r["object"] for r in rows}):
        at = [r["outcomes"][head] == "success" for r in rows if r["object"] == name]
        by_object[name] = stats.rate(sum(at), len(at))
    return {**stats.rate(outcomes.count("success"), len(outcomes)), "failures": dict(sorted(failures.items())),
            "by_distance": by_distance, "by_object": by_object}


def evaluate(world: WorldSettings, policy: GuidePickPolicy, encoder: PairEncoder, settings, seed: int,
             primary: str) -> tuple[dict, list[dict]]:
    """All trials (settings.trials_per_distance at each of settings.distances); returns (metrics, per-trial rows)."""
    start = time.perf_counter()
    heads = (primary,) + tuple(h for h in PICK_HEADS if h != primary)
    scene = GuidePickScene(world)
    rows = []
    jobs = [(d, i) for d in settings.distances for i in range(settings.trials_per_distance)]
    try:
        for index, (distance, _) in enumerate(tqdm(jobs, desc="evaluate guide_pick", unit="trial")):
            rng = seeding.rng(seed, STAGE, TASK, index)
            row = run_trial(scene, policy, encoder, rng, distance, settings.bearing_deg, heads)
            rows.append({"trial": index, **row})
    finally:
        scene.close()
    metrics = {**_summary(rows, primary, settings.distances), "pick_head": primary,
               "by_pick_head": {h: _summary(rows, h, settings.distances) for h in heads},
               "steps_mean": sum(r["steps"] for r in rows) / len(rows), "seconds": time.perf_counter() - start}
    table = [{"trial": r["trial"], "distance": r["distance"], "object": r["object"],
              "bearing_deg": round(r["bearing_deg"], 3), "steps": r["steps"],
              **{f"outcome_{h}": r["outcomes"][h] for h in heads}} for r in rows]
    return metrics, table
