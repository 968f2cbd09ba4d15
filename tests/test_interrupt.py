"""A stage killed mid-run (Ctrl-C, or SIGKILL as from the OOM killer) leaves no output that looks finished,
`dvc status` shows it as to be rerun, and the rerun gives the same result as the uninterrupted run.

Runs in the tiny profile's reproduced copy (conftest). The kill lands at a seeded random moment after the
stage's own progress bar has appeared, so it always interrupts real work.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import run, stage_result, untimed

from pickbench import store

# (stage, the progress bar that shows it is working): one of each kind of stage, with worker pools (demos,
# evaluate) and without (features).
STAGES = [("demos@cobot_grasp", "demos cobot_grasp"),
          ("features@cobot_grasp-densenet121", "features densenet121"),
          ("evaluate@cobot_grasp-mobilenet_v2", "evaluate cobot_grasp: render")]


def _interrupt(repo, env, stage: str, marker: str, sig: int, delay: float, log) -> None:
    """Run the stage (forced) and send `sig` to its whole process group `delay` s after `marker` shows."""
    with open(log, "w") as sink:
        # Its own process group, so that the signal reaches dvc, the stage and its workers as Ctrl-C would; and
        # SIGINT's default action restored (a shell without job control starts background jobs ignoring it).
        proc = subprocess.Popen(["dvc", "repro", "-f", "-s", stage], cwd=repo, env=env, stdout=sink,
                                stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while marker not in log.read_text(errors="replace"):
        assert proc.poll() is None, f"{stage} ended before its progress showed:\n{log.read_text()[-2000:]}"
        assert time.monotonic() < deadline, f"{stage} never showed {marker!r}"
        time.sleep(0.05)
    time.sleep(delay)
    assert proc.poll() is None, f"{stage} finished before the signal; the test must interrupt real work"
    os.killpg(proc.pid, sig)
    assert proc.wait(timeout=120) != 0


@pytest.mark.parametrize("stage,marker", STAGES)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_an_interrupted_stage_is_rerun_and_gives_the_same_result(reproduced, env, stage, marker, sig, tmp_path):
    before = stage_result(reproduced, stage)
    delay = np.random.default_rng([int(sig), len(stage)]).uniform(0.0, 0.5)
    _interrupt(reproduced, env, stage, marker, sig, delay, tmp_path / "log")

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
