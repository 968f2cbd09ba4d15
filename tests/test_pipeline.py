"""The whole pipeline on the tiny profile, by `dvc repro`, in a temporary copy of the repository."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

BACKBONES = ("resnet50", "vgg16", "vgg19")
COBOT_BACKBONES = ("mobilenet_v2", "densenet121", "resnext50_32x4d", "mnasnet1_0")


def _run(cmd, cwd, env=None):
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


@pytest.fixture(scope="module")
def repo(root, tmp_path_factory) -> Path:
    """A copy of the working tree (tracked and untracked-but-not-ignored files), as a fresh git repo."""
    dest = tmp_path_factory.mktemp("clone") / "pickbench"
    listed = _run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], root).splitlines()
    for name in listed:
        src = root / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    for generated in ("dvc.lock", "reports"):
        if (dest / generated).is_dir():
            shutil.rmtree(dest / generated)
        elif (dest / generated).exists():
            (dest / generated).unlink()
    git = ["git", "-c", "user.email=test@pickbench", "-c", "user.name=test"]
    _run(["git", "init", "-q"], dest)
    _run(git + ["add", "-A"], dest)
    _run(git + ["commit", "-q", "-m", "copy"], dest)
    _run([sys.executable, "-m", "pickbench.params", "profile=tiny"], dest)
    return dest


@pytest.fixture(scope="module")
def env():
    return {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}


@pytest.fixture(scope="module")
def reproduced(repo, env) -> Path:
    _run(["dvc", "repro"], repo, env)
    return repo


def _metrics(repo, stage, name):
    return json.loads((repo / "reports" / "metrics" / stage / f"{name}.json").read_text())


def test_demos_metrics(reproduced):
    demos = _metrics(reproduced, "demos", "guide_pick")
    for key in ("episodes", "samples", "expert_success_rate", "seconds"):
        assert key in demos
    assert demos["episodes"] == 10 and demos["samples"] > demos["episodes"]
    assert demos["expert_success_rate"] >= 0.75


@pytest.mark.parametrize("backbone", BACKBONES)
def test_features_train_and_evaluate_metrics(reproduced, backbone):
    f = _metrics(reproduced, "features", f"guide_pick-{backbone}")
    assert f["weights"] in ("imagenet", "random") and f["dtype"] == "float16"
    assert f["images_per_second"] > 0 and len(f["feature_shape"]) == 3
    t = _metrics(reproduced, "train", f"guide_pick-{backbone}")
    for key in ("guide_accuracy", "pick_joint_mae_deg", "pick_mse", "epoch_seconds"):
        assert isinstance(t[key], float)
    assert 0.0 <= t["guide_accuracy"] <= 1.0
    e = _metrics(reproduced, "evaluate", f"guide_pick-{backbone}")
    assert e["trials"] == 3 and set(e["by_distance"]) == {"0.5", "1.0", "1.5"}
    successes = round(e["success_rate"] * e["trials"])
    assert sum(e["failures"].values()) == e["trials"] - successes
    assert e["ci95"][0] <= e["success_rate"] <= e["ci95"][1]
    assert set(e["by_pick_head"]) == {"paper", "projection"}


def test_cobot_demos_metrics(reproduced):
    demos = _metrics(reproduced, "demos", "cobot_grasp")
    assert demos["episodes"] == demos["samples"] == 24
    assert demos["expert_success_rate"] >= 0.9 and sum(demos["oracle_outcomes"].values()) == 24


@pytest.mark.parametrize("backbone", COBOT_BACKBONES)
def test_cobot_features_train_and_evaluate_metrics(reproduced, backbone):
    f = _metrics(reproduced, "features", f"cobot_grasp-{backbone}")
    assert f["weights"] in ("imagenet", "random") and f["dtype"] == "float16" and f["samples"] == 24
    t = _metrics(reproduced, "train", f"cobot_grasp-{backbone}")
    for key in ("episodes", "final_loss", "train_success_rate", "forward_seconds", "backward_seconds"):
        assert key in t
    assert t["episodes"] == 30 and t["head"] == "projection-rotation"
    assert set(t["by_head"]) == {"projection-rotation", "projection-fixed", "paper-fixed"}
    curve = (reproduced / "reports" / "plots" / "train" / f"cobot_grasp-{backbone}" / "projection-rotation.csv")
    assert curve.read_text().splitlines()[0] == "session,episode,loss,accuracy,epsilon"
    e = _metrics(reproduced, "evaluate", f"cobot_grasp-{backbone}")
    assert e["trials"] == 5 and e["by_object_set"]["seen"]["trials"] == 3 and e["by_object_set"]["unseen"]["trials"] == 2
    assert set(e["failures"]) <= {"closed_on_nothing", "dropped", "unreachable", "collision"}
    assert set(e["by_head"]) == set(t["by_head"])


def test_report_shows_every_backbone_beside_the_paper(reproduced):
    text = (reproduced / "reports" / "README.md").read_text()
    for backbone in BACKBONES:
        assert f"| {backbone} |" in text
    assert "paper 1, real robot" in text and "43/55" in text
    for backbone in COBOT_BACKBONES:
        assert f"| {backbone} |" in text
    assert "76.3 % / 89.9 %" in text  # paper 2's MobileNet, seen / unseen
    for name in ("guide_pick_success_by_distance", "cobot_grasp_seen_unseen", "cobot_grasp_learning_curves"):
        assert (reproduced / "reports" / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_repro_is_then_up_to_date_and_a_head_change_reruns_only_its_branch(reproduced, env):
    assert "up to date" in _run(["dvc", "status"], reproduced, env)
    params = reproduced / "params.yaml"
    data = yaml.safe_load(params.read_text())
    data["train"]["guide_pick"]["lr"] = 0.002
    params.write_text(yaml.safe_dump(data, sort_keys=False))
    status = _run(["dvc", "status"], reproduced, env)
    for backbone in BACKBONES:
        assert f"train@guide_pick-{backbone}" in status
    assert "demos@" not in status and "features@" not in status and "cobot_grasp" not in status
