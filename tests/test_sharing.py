"""Sharing work between machines through a DVC remote (a local folder here, as docs/cluster.md shows): what one
checkout computed, a fresh clone pulls instead of recomputing."""
from __future__ import annotations

import subprocess

from pickbench.core import store

from conftest import run

GIT = ["git", "-c", "user.email=test@pickbench", "-c", "user.name=test"]


def test_a_clone_pulls_the_pipelines_outputs_from_a_remote_and_has_nothing_to_rerun(reproduced_copy, env, tmp_path):
    repo, remote, clone = reproduced_copy, tmp_path / "remote", tmp_path / "clone"
    run(["dvc", "remote", "add", "-d", "shared", str(remote)], repo, env)
    run(GIT + ["add", "-A"], repo)
    run(GIT + ["commit", "-q", "-m", "the tiny results, and a remote"], repo)
    run(["dvc", "push"], repo, env)
    run(["git", "clone", "-q", str(repo), str(clone)], tmp_path)
    assert not list(clone.glob("data/models/*/*/*.pt"))  # git holds no data: DVC's outputs are ignored
    out = run(["dvc", "pull"], clone, env)
    assert "fetched" in out, out
    assert "Data and pipelines are up to date." in run(["dvc", "status"], clone, env)
    for model in sorted((repo / "data" / "models").rglob("*.pt")):
        pulled = clone / model.relative_to(repo)
        assert store.file_sha256(pulled) == store.file_sha256(model), pulled
    # Nothing reran: a repro in the clone finds every stage up to date.
    done = subprocess.run(["dvc", "repro", "--dry"], cwd=clone, env=env, capture_output=True, text=True)
    assert done.returncode == 0 and "Running stage" not in done.stdout, done.stdout[-2000:]
