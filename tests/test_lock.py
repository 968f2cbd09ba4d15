"""tools/lock.py: a code change that changes no tiny output is recorded in dvc.lock without a rerun, and only
then; one that changes an output, a params value or a data dependency is refused."""
from __future__ import annotations

import json

import pytest
import yaml

from conftest import copy_paths
from pickbench.core.errors import DataError
from tools import lock

CODE = "pickbench/sim/camera.py"  # shared by every task's demos, training and evaluation


def _comment(repo, path=CODE) -> None:
    with open(repo / path, "a") as file:
        file.write("# a comment: the code changes, what it computes does not\n")


def _stages_depending_on(repo, folder: str) -> set[str]:
    return {name for name, stage in lock.lock_stages(repo).items() if any(d["path"] == folder for d in stage["deps"])}


def test_differences_name_each_output_that_changed_and_no_timing(reproduced, tmp_path):
    copy_paths(reproduced, tmp_path, ["dvc.lock", "reports"])
    assert lock.differences(reproduced, tmp_path) == []
    demos = tmp_path / "reports/metrics/demos/guide_pick.json"
    metrics = json.loads(demos.read_text())
    metrics["seconds"] *= 2  # a timing: not an output that differs
    demos.write_text(json.dumps(metrics))
    assert lock.differences(reproduced, tmp_path) == []
    metrics["expert_success_rate"] /= 2
    demos.write_text(json.dumps(metrics))
    stages = yaml.safe_load((tmp_path / "dvc.lock").read_text())
    features = stages["stages"]["features@guide_pick-vgg16"]["outs"][0]
    features["md5"] = "0" * 32 + ".dir"  # another feature map
    (tmp_path / "dvc.lock").write_text(yaml.safe_dump(stages, sort_keys=False))
    assert lock.differences(reproduced, tmp_path) == [
        "demos@guide_pick: reports/metrics/demos/guide_pick.json",
        f"features@guide_pick-vgg16: {features['path']}"]
    assert lock.differences(reproduced, tmp_path, ["demos@guide_pick", "train@guide_pick-vgg16"]) == [
        "demos@guide_pick: reports/metrics/demos/guide_pick.json"]


def test_record_records_changed_code_and_keeps_every_output_s_hash(root, tmp_path):
    lock.git_copy(root, tmp_path)
    before = lock.lock_stages(tmp_path)
    _comment(tmp_path)
    assert set(lock.record(tmp_path)) == _stages_depending_on(tmp_path, "pickbench/sim")
    assert lock.unrecorded(tmp_path) == []
    after = lock.lock_stages(tmp_path)
    for name, stage in after.items():  # only pickbench/sim's hash moved
        assert stage["outs"] == before[name]["outs"] and stage["params"] == before[name]["params"]
        assert [d for d in stage["deps"] if d["path"] != "pickbench/sim"] == \
               [d for d in before[name]["deps"] if d["path"] != "pickbench/sim"]


def test_record_refuses_a_params_change_and_leaves_the_lock(root, tmp_path):
    lock.git_copy(root, tmp_path)
    _comment(tmp_path)
    params = yaml.safe_load((tmp_path / "params.yaml").read_text())
    params["evaluate"]["seed"] += 1
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    committed = (tmp_path / "dvc.lock").read_bytes()
    with pytest.raises(DataError, match=r"must rerun \(`make repro`\): check_params: params params.yaml .*evaluate"):
        lock.record(tmp_path)
    assert (tmp_path / "dvc.lock").read_bytes() == committed


def test_prove_reproduces_both_sides_and_records_only_what_agrees(root, tmp_path):
    """One branch (demos@guide_pick, of 2 episodes, and the check before it) on the tiny profile, at the copy's
    commit and in its working tree: a comment is recorded for those stages alone; demos in other shards are
    refused."""
    repo, branch, two = tmp_path / "repo", {"check_params", "demos@guide_pick"}, ["demos.guide_pick.episodes=2"]
    repo.mkdir()
    lock.git_copy(root, repo)
    _comment(repo)
    assert set(lock.prove(repo, "HEAD", ["demos@guide_pick"], two, keep=tmp_path)) == branch
    stale = {line.split(":")[0] for line in lock.unrecorded(repo)}
    assert stale == _stages_depending_on(repo, "pickbench/sim") - branch
    tiny = repo / "conf/profile/tiny.yaml"
    tiny.write_text(tiny.read_text().replace("    shard_size: 20\n", "    shard_size: 1\n", 1))
    recorded = (repo / "dvc.lock").read_bytes()
    with pytest.raises(DataError, match=r"changes 1 tiny output\(s\) against HEAD.*demos@guide_pick: data/demos/guid"):
        lock.prove(repo, "HEAD", ["demos@guide_pick"], two, keep=tmp_path)
    assert (repo / "dvc.lock").read_bytes() == recorded
