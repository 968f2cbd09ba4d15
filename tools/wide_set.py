"""The rule that chooses cobot_grasp.wide, the wide unseen evaluation's objects:

    python -m tools.wide_set   # prints the list, for conf/cobot_grasp.yaml

pybullet_data's random_urdfs in order of their number, leaving out any in the seen or unseen set, the first
WIDE_SIZE that the oracle's grasp lifts in every one of its tries and that stand still once settled
(pickbench/tasks/cobot_grasp/graspable.py): many shapes unlike the seen set's, each one that a grasp can
certainly lift, so that a failure on them is the policy's. The params' world decides the tries (graspable's
trial_world).
"""
from __future__ import annotations

from pickbench.core import config
from pickbench.tasks.cobot_grasp.graspable import TRIES, graspabilities, trial_world

WIDE_SIZE = 24
RANDOM_OBJECTS = 1000  # random_000 to random_999
BATCH = 8  # candidates tried at a time


def wide_set(world) -> tuple[list[str], dict]:
    """The rule's list for `world`, and the graspability of every candidate it tried."""
    others = set(world.seen) | set(world.unseen)
    candidates = [f"random_{n:03d}" for n in range(RANDOM_OBJECTS) if f"random_{n:03d}" not in others]
    chosen, tried = [], {}
    while len(chosen) < WIDE_SIZE and candidates:
        batch, candidates = candidates[:BATCH], candidates[BATCH:]
        tried |= graspabilities(batch, world)
        chosen += [name for name in batch if tried[name].lifts == TRIES and tried[name].problem is None]
    return chosen[:WIDE_SIZE], tried


def main() -> None:
    chosen, tried = wide_set(trial_world(config.load(["cobot_grasp"]).cobot_grasp))
    for name, found in tried.items():
        print(f"{name}: {found.lifts} of {TRIES} lifted ({found.outcomes}); {'chosen' if name in chosen else 'left out'}")
    print(f"wide: [{', '.join(chosen)}]")


if __name__ == "__main__":
    main()
