"""The pools on a Ray cluster ($PICKBENCH_RAY; here `local`, a private instance per process): jobs and errors as
the process pool gives them, and the stages' outputs bit for bit those of the process pool."""
from __future__ import annotations

import operator
import os
import subprocess
import sys

import pytest

from pickbench.core import store
from pickbench.core.errors import DataError, ParamsError, WorkerError
from pickbench.core.pool import RAY_ENV, WORKERS_ENV, WorkerPool, shared_queue

from conftest import copy_paths


@pytest.fixture()
def on_ray(monkeypatch):
    monkeypatch.setenv(RAY_ENV, "local")
    monkeypatch.setenv(WORKERS_ENV, "2")


def test_results_come_in_job_order_each_job_to_a_free_worker(on_ray):
    with WorkerPool(None, (), "demos guide_pick") as workers:
        assert len(workers.actors) == 2
        assert list(workers.map(abs, [-3, 1, -2, 5, -8])) == [3, 1, 2, 5, 8]
        queue = shared_queue()  # the jobs' functions come from modules the workers import: not this one
        assert list(workers.map(operator.methodcaller("put", 7), [queue, queue])) == [None, None]
        assert [queue.get(), queue.get()] == [7, 7]


def test_a_jobs_error_is_raised_as_itself(on_ray):
    with pytest.raises(ValueError, match="invalid literal"), WorkerPool(None, (), "demos guide_pick") as workers:
        list(workers.map(int, ["1", "x"]))


def test_a_worker_that_cannot_start_says_why_as_the_stage_would(on_ray, tmp_path):
    with pytest.raises(DataError, match="manifest.json is missing"):
        with WorkerPool(store.read_manifest, (tmp_path,), "demos guide_pick") as workers:
            list(workers.map(abs, [1, 2]))


def test_a_worker_that_dies_stops_the_pool_with_a_message(on_ray):
    with pytest.raises(WorkerError, match=r"demos guide_pick: one of its 2 Ray workers died .* set "
                                          r"PICKBENCH_WORKERS below 2"):
        with WorkerPool(None, (), "demos guide_pick") as workers:
            list(workers.map(os._exit, [1, 1]))


def test_ray_missing_is_a_plain_message(on_ray, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails, as where the extra is not installed
    with pytest.raises(ParamsError, match=r"PICKBENCH_RAY='local' asks for a Ray cluster, and ray is not "
                                          r"installed: `pip install -e '.\[ray\]'`, or unset PICKBENCH_RAY"):
        WorkerPool(None, (), "demos guide_pick")


# (stage, task, backbone, its inputs, the outputs compared): one of each kind of pool, on the tiny pipeline's data.
STAGES = [("demos", "cobot_grasp", None, [], ["data/demos/cobot_grasp"]),
          ("train", "cobot_grasp", "mnasnet1_0", ["data/demos/cobot_grasp", "data/features/cobot_grasp/mnasnet1_0"],
           ["data/models/cobot_grasp/mnasnet1_0"]),
          ("evaluate", "cobot_grasp", "mnasnet1_0", ["data/features/cobot_grasp/mnasnet1_0",
                                                     "data/models/cobot_grasp/mnasnet1_0"],
           ["reports/plots/evaluate/cobot_grasp-mnasnet1_0.csv"]),
          ("evaluate", "guide_pick", "mobilenet_v2", ["data/features/guide_pick/mobilenet_v2",
                                                      "data/models/guide_pick/mobilenet_v2"],
           ["reports/plots/evaluate/guide_pick-mobilenet_v2.csv", "data/strips/guide_pick/mobilenet_v2.npz"])]


def _digests(repo, paths) -> dict[str, str]:
    """{file: sha256} of the files and folders' files."""
    files = [f for p in paths for f in ((repo / p).rglob("*") if (repo / p).is_dir() else [repo / p])]
    return {str(f.relative_to(repo)): store.file_sha256(f) for f in sorted(files) if f.is_file()}


@pytest.mark.parametrize("stage,task,backbone,inputs,compared", STAGES, ids=[f"{s}-{t}" for s, t, *_ in STAGES])
def test_a_stage_on_ray_gives_the_process_pools_outputs(stage, task, backbone, inputs, compared, reproduced,
                                                        root, env, tmp_path):
    """The stage run with its pool on a local Ray instance, two workers, on the reproduced tiny pipeline's
    inputs: its outputs byte for byte those of the tiny run (which test_determinism holds equal to pools of one
    and two worker processes)."""
    copy_paths(reproduced, tmp_path, [*inputs, "params.yaml"])
    done = subprocess.run([sys.executable, "-m", f"stages.{stage}", task, *([backbone] if backbone else [])],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env={**env, "PYTHONPATH": str(root), RAY_ENV: "local", WORKERS_ENV: "2"})
    assert done.returncode == 0, done.stderr[-3000:]
    assert "RayWorker" in done.stderr, "the pool's jobs did not run on Ray"
    ours, theirs = _digests(tmp_path, compared), _digests(reproduced, compared)
    assert ours and ours == theirs
