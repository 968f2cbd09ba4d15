"""Bad input, answered as a newcomer needs: the real command exits non-zero with a message that says what is
wrong and what would be valid, no traceback, and nothing in the working folder changed. The README's
troubleshooting table shows every one of these messages (checked here).

Each case runs in its own folder holding the tiny profile's params.yaml (with the case's edit) and only the
data the command reads, copied from the tiny pipeline's reproduced copy; a case that reads no data does not wait
for that pipeline.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from conftest import copy_paths

COBOT = "data/demos/cobot_grasp"
COBOT_FEATURES = "data/features/cobot_grasp/mnasnet1_0"
COBOT_MODELS = "data/models/cobot_grasp/mnasnet1_0"  # one checkpoint per training seed
COBOT_MODEL = f"{COBOT_MODELS}/seed0.pt"


@dataclass
class Case:
    command: list[str]  # python -m <module> <args>
    message: str  # what stderr must say; the README's troubleshooting table shows it too
    params: dict = field(default_factory=dict)  # dotted key -> value, set in params.yaml
    data: tuple[str, ...] = ()  # paths copied from the reproduced tiny copy
    damage: object = None  # (work folder) -> None: breaks a copied file


def _truncate_first_shard(work: Path) -> None:
    shard = work / COBOT / "shard-0000.npz"
    shard.write_bytes(shard.read_bytes()[: shard.stat().st_size // 2])


def _features_of_other_demos(work: Path) -> None:
    manifest = work / COBOT_FEATURES / "manifest.json"
    data = json.loads(manifest.read_text())
    data["demos_shards"][0] = "0" * 64  # as if the demos had been rerun after the features
    manifest.write_text(json.dumps(data))


def _empty_stats(work: Path) -> None:
    (work / COBOT_FEATURES / "channel_stats.npy").write_bytes(b"")


def _other_stats(work: Path) -> None:
    import numpy as np

    path = work / COBOT_FEATURES / "channel_stats.npy"
    np.save(path, np.load(path) * 2)  # the right shape, other values: as from another features run


def _garbage_model(work: Path) -> None:
    (work / COBOT_MODEL).write_bytes(b"not a checkpoint")


def _model_that_runs_code(work: Path) -> None:
    import torch

    torch.save({"head": argparse.Namespace(note="unpickling this would run code")}, work / COBOT_MODEL)


TRAIN, EVALUATE, DEMOS, FEATURES = "stages.train", "stages.evaluate", "stages.demos", "stages.features"
COBOT_TRAIN = [TRAIN, "cobot_grasp", "mnasnet1_0"]
COBOT_EVALUATE = [EVALUATE, "cobot_grasp", "mnasnet1_0"]
CASES = {
    "unknown task": Case([TRAIN, "pick_anything", "vgg16"],
                         "unknown task 'pick_anything'; valid tasks: guide_pick, cobot_grasp, cobot_grasp_hard"),
    "unknown backbone": Case([FEATURES, "guide_pick", "alexnet"], "unknown backbone 'alexnet'; valid backbones: "),
    "unknown profile": Case(["pickbench.core.params", "profile=fast"], "unknown profile 'fast'; valid profiles: paper, tiny"),
    "misspelt key": Case([EVALUATE, "guide_pick", "vgg16"],
                         "params: evaluate.guide_pick.trials: unknown key; valid keys of evaluate.guide_pick: ",
                         {"evaluate.guide_pick.trials": 3}),
    "misspelt key, checked first": Case(["stages.check_params"], "params: train.guide_pick.lrr: unknown key (did you "
                                        "mean 'lr'?); valid keys of train.guide_pick: ", {"train.guide_pick.lrr": 0.01}),
    "misspelt choice": Case(["stages.check_params"], "params: features.precision: 'bf61' is not one of the valid "
                              "choices (did you mean 'bf16'?): auto, fp32, bf16", {"features.precision": "bf61"}),
    "wrong type": Case(COBOT_TRAIN, "params: train.cobot_grasp.lr: expected a number, got 'fast'",
                       {"train.cobot_grasp.lr": "fast"}, (COBOT, COBOT_FEATURES)),
    "negative count": Case([EVALUATE, "guide_pick", "vgg16"],
                           "params: evaluate.guide_pick.trials_per_distance: -1 is out of range; valid: 1 to ",
                           {"evaluate.guide_pick.trials_per_distance": -1}),
    "probability above 1": Case([DEMOS, "guide_pick"],
                                "params: demos.guide_pick.noise_prob: 1.5 is out of range; valid: 0.0 to 1.0",
                                {"demos.guide_pick.noise_prob": 1.5}),
    "empty object set": Case([DEMOS, "cobot_grasp"], "params: cobot_grasp.unseen: expected a non-empty list",
                             {"cobot_grasp.unseen": []}),
    "objects in both sets": Case([DEMOS, "cobot_grasp"],
                                 "params: cobot_grasp: the seen and unseen object sets share duck; they must not mix",
                                 {"cobot_grasp.unseen": ["duck"]}),
    "unknown object": Case(["stages.check_params"], "params: cobot_grasp.wide[0]: 'duk' names no object (did you "
                           "mean 'duck'?)", {"cobot_grasp.wide": ["duk"]}),
    "object that cannot be grasped": Case(["stages.check_params"], "random_036 (cobot_grasp.unseen): the oracle's "
                                          "grasp from above lifted it in only 4 of 8 tries (dropped 4); 7 are needed",
                                          {"cobot_grasp.unseen": ["screwdriver", "random_036"]}),
    "grid too coarse": Case([DEMOS, "cobot_grasp"], "params: cobot_grasp.grid_cells: 8 cells over ",
                            {"cobot_grasp.grid_cells": 8}),
    "look range reversed": Case([DEMOS, "cobot_grasp_hard"], "params: cobot_grasp_hard.look.patch_side: expected "
                                "[low, high] with low <= high, got [0.12, 0.03]",
                                {"cobot_grasp_hard.look.patch_side": [0.12, 0.03]}),
    "graspable distractor": Case([DEMOS, "cobot_grasp_hard"], "params: cobot_grasp_hard.look.distractor_side[0]: 0.05 is "
                                 "out of range; valid: 0.09 to 0.3", {"cobot_grasp_hard.look.distractor_side": [0.05, 0.1]}),
    "missing demos": Case([FEATURES, "cobot_grasp", "mnasnet1_0"],
                          f"{COBOT}/manifest.json is missing (the shard manifest); run the stage that writes it"),
    "truncated shard": Case([FEATURES, "cobot_grasp", "mnasnet1_0"],
                            f"{COBOT}/shard-0000.npz is truncated or corrupt (checksum differs from manifest.json)",
                            data=(COBOT,), damage=_truncate_first_shard),
    "features of other demos": Case(COBOT_TRAIN, f"{COBOT_FEATURES} was made from other demos (",
                                    data=(COBOT, COBOT_FEATURES), damage=_features_of_other_demos),
    "missing model": Case(COBOT_EVALUATE, f"{COBOT_MODELS} holds no trained heads (seed<s>.pt); run the train "
                          "stage that writes it", data=(COBOT_FEATURES,)),
    "corrupt model": Case(COBOT_EVALUATE, f"{COBOT_MODEL} does not load as a safe checkpoint (weights_only=True)",
                          data=(COBOT_FEATURES, COBOT_MODELS), damage=_garbage_model),
    "model that runs code": Case(COBOT_EVALUATE,
                                 f"{COBOT_MODEL} does not load as a safe checkpoint (weights_only=True)",
                                 data=(COBOT_FEATURES, COBOT_MODELS), damage=_model_that_runs_code),
    "empty statistics": Case(COBOT_EVALUATE, f"{COBOT_FEATURES}/channel_stats.npy is corrupt (No data left in file); "
                             "rerun the features stage", data=(COBOT_FEATURES, COBOT_MODELS), damage=_empty_stats),
    "statistics of other features": Case(COBOT_EVALUATE, f"{COBOT_FEATURES}/channel_stats.npy is not the statistics "
                                         "the model was trained with", data=(COBOT_FEATURES, COBOT_MODELS),
                                         damage=_other_stats),
    "cameras that see no object": Case([DEMOS, "guide_pick"], "m in view of both cameras: lower "
                                       "demos.guide_pick.bearing_deg", {"guide_pick.camera.pitch_deg": 85.0}),
    "exploding loss": Case(COBOT_TRAIN, "the loss became ", {"train.cobot_grasp.lr": 1.0},
                           (COBOT, COBOT_FEATURES)),
}


def _snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _set(data: dict, dotted: str, value) -> None:
    *parents, last = dotted.split(".")
    for key in parents:
        data = data[key]
    data[last] = value


def _stops_with_its_message_and_changes_nothing(name: str, params_file: Path, data_source: Path | None, root: Path,
                                                work: Path) -> None:
    case = CASES[name]
    work.mkdir()
    params = yaml.safe_load(params_file.read_text())
    for key, value in case.params.items():
        _set(params, key, value)
    (work / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    copy_paths(root, work, ["conf"])
    if case.data:
        copy_paths(data_source, work, case.data)
    if case.damage:
        case.damage(work)
    before = _snapshot(work)

    env = {**os.environ, "PYTHONPATH": str(root)}
    done = subprocess.run([sys.executable, "-m", *case.command], cwd=work, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode != 0, f"{name}: exited 0\n{done.stdout[-2000:]}"
    assert "Traceback" not in done.stderr, f"{name}: a traceback instead of a message:\n{done.stderr[-3000:]}"
    assert case.message in done.stderr, f"{name}: expected {case.message!r} in:\n{done.stderr[-2000:]}"
    assert _snapshot(work) == before, f"{name}: the failed command changed files"


# The cases that read no data run while the tiny pipeline is reproduced; the others on its outputs.
@pytest.mark.parametrize("name", [name for name, case in CASES.items() if not case.data])
def test_bad_params_or_names_stop_with_a_clear_message_and_change_nothing(name, tiny_params, root, tmp_path):
    _stops_with_its_message_and_changes_nothing(name, tiny_params, None, root, tmp_path / "work")


@pytest.mark.parametrize("name", [name for name, case in CASES.items() if case.data])
def test_bad_data_stops_with_a_clear_message_and_changes_nothing(name, reproduced, root, tmp_path):
    _stops_with_its_message_and_changes_nothing(name, reproduced / "params.yaml", reproduced, root, tmp_path / "work")


def test_the_readme_troubleshooting_table_shows_every_message(root):
    readme = (root / "README.md").read_text()
    table = readme.split("## Troubleshooting", 1)[1]
    shown = [re.sub(r"[^a-z0-9]+", " ", row.lower()) for row in table.splitlines() if row.startswith("| `")]
    for name, case in CASES.items():
        wanted = re.sub(r"[^a-z0-9]+", " ", case.message.lower()).strip()
        # The README shows the message with this repository's example names; its words must be there.
        assert any(wanted in row for row in shown), f"the README's troubleshooting table lacks {name!r}: {case.message}"
