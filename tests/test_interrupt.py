"""A stage killed mid-run (Ctrl-C, or SIGKILL as from the OOM killer) leaves no output that looks finished,
`dvc status` shows it as to be rerun, and the rerun gives the same result as the uninterrupted run.

Each runs in its own copy of the reproduced tiny pipeline (conftest), with pools of two worker processes. The
stage holds at a seeded share of its progress bar (pickbench/core/progress.py's PICKBENCH_HOLD) and the signal
lands while it is held, so it always interrupts real work, however fast the machine runs the stage.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pickbench.core import store
from pickbench.core.pool import WORKERS_ENV
from pickbench.core.progress import HOLD_ENV
from tools import repro
from tools.lock import stage_result, untimed

from conftest import run

# (stage, the progress bar it holds at, the signal): every kind of stage of both task families, with worker pools
# (demos, evaluate, cobot_grasp's train) and without (features, guide_pick's train); each family gets Ctrl-C on
# two of its kinds and SIGKILL on the other two.
STAGES = [("demos@cobot_grasp", "demos cobot_grasp", signal.SIGKILL),
          ("features@cobot_grasp-densenet121", "features densenet121", signal.SIGINT),
          ("train@cobot_grasp-mnasnet1_0", "train cobot_grasp", signal.SIGKILL),
          ("evaluate@cobot_grasp-mobilenet_v2", "evaluate cobot_grasp: render", signal.SIGINT),
          ("demos@guide_pick", "demos guide_pick", signal.SIGINT),
          ("features@guide_pick-vgg16", "features vgg16", signal.SIGKILL),
          ("train@guide_pick-mobilenet_v2", "train guiding head", signal.SIGINT),
          ("evaluate@guide_pick-resnet50", "evaluate guide_pick", signal.SIGKILL)]

def _interrupt(repo, env, stage: str, bar: str, sig: int, share: float, log) -> None:
    """Run the stage (forced), held once `share` of its progress bar `bar` is done, and send `sig` to its whole
    process group while it is held."""
    with open(log, "w") as sink:
        # Its own process group, so that the signal reaches dvc, the stage and its workers as Ctrl-C would; and
        # SIGINT's default action restored (a shell without job control starts background jobs ignoring it).
        proc = subprocess.Popen(["dvc", "repro", "-f", "-s", stage], cwd=repo, env={**env, HOLD_ENV: f"{bar}@{share}"},
                                stdout=sink, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_until_held(proc, log, stage, bar)
    os.killpg(proc.pid, sig)
    assert proc.wait(timeout=120) != 0


def _wait_until_held(proc, log, stage: str, bar: str) -> None:
    deadline = time.monotonic() + 300
    while f"pickbench: held at {bar} " not in log.read_text(errors="replace"):
        assert proc.poll() is None, f"{stage} ended before it held at {bar!r}:\n{log.read_text()[-2000:]}"
        assert time.monotonic() < deadline, f"{stage} never held at {bar!r}:\n{log.read_text()[-2000:]}"
        time.sleep(0.05)


def _processes_in(folder) -> list[int]:
    """The processes whose working folder is folder (Linux's /proc)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.readlink(f"/proc/{pid}/cwd") == str(folder):
                found.append(int(pid))
        except OSError:  # gone, or not ours to read
            pass
    return found


@pytest.mark.parametrize("stage,bar,sig", STAGES, ids=[f"{sig.name}-{stage}" for stage, _, sig in STAGES])
def test_an_interrupted_stage_is_rerun_and_gives_the_same_result(reproduced_copy, env, stage, bar, sig, tmp_path):
    reproduced, env = reproduced_copy, {**env, WORKERS_ENV: "2"}
    before = stage_result(reproduced, stage)
    share = round(float(np.random.default_rng([int(sig), len(stage)]).uniform(0.05, 1.0)), 3)
    _interrupt(reproduced, env, stage, bar, sig, share, tmp_path / "log")

    status = run(["dvc", "status", stage], reproduced, env)
    assert stage in status, f"dvc status does not flag the interrupted {stage}:\n{status}"
    for path, expected in before.items():
        target = reproduced / path
        if not target.exists():
            continue
        # Anything left in an output's place must be the complete output, never a partial one.
        if path.endswith(".json"):
            assert untimed(json.loads(target.read_text())) == expected, f"{path} is partial"
        else:
            store.read_all(target)  # every shard its manifest lists, each checked against its checksum

    run(["dvc", "repro"], reproduced, env)
    assert stage_result(reproduced, stage) == before
    assert "up to date" in run(["dvc", "status"], reproduced, env)


def test_make_repro_passes_a_sigterm_on_to_the_stage_and_records_how_the_call_ended(reproduced_copy, env, tmp_path):
    """SIGTERM sent to make repro's process alone (tools/repro.py) stops dvc and its stage, leaving nothing
    running, and the call's record says it ended so."""
    stage, bar, log = "demos@guide_pick", "demos guide_pick", tmp_path / "log"
    with open(log, "w") as sink:
        proc = subprocess.Popen([sys.executable, "-m", "tools.repro", "-f", "-s", stage], cwd=reproduced_copy,
                                env={**env, HOLD_ENV: f"{bar}@0.5"}, stdout=sink, stderr=subprocess.STDOUT,
                                start_new_session=True)
    _wait_until_held(proc, log, stage, bar)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) != 0
    deadline = time.monotonic() + 60
    while _processes_in(reproduced_copy) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _processes_in(reproduced_copy) == [], f"make repro left processes running:\n{log.read_text()[-2000:]}"
    last = repro.read_runs(reproduced_copy / repro.RUNS)[-1]
    assert last["args"] == ["-f", "-s", stage] and last["returncode"] not in (None, 0) and last["seconds"] > 0
