"""The sweeps table: which experiments count, which point wins, and the command lines it queues."""
from __future__ import annotations

import numpy as np
import pytest

from pickbench.core import stats
from pickbench.core.errors import ParamsError
from tools import sweeps

METRICS = "reports/metrics/evaluate/guide_pick-vgg16.json"


def _row(name, params, drift=None, trials=1, rate=1.0):
    # as the evaluate stage writes it; the interval of two seeds' trials, each half of them at `rate`
    half = [[True] * round(rate * trials / 2) + [False] * (trials // 2 - round(rate * trials / 2))] * 2
    entry = {"success_rate": rate, "trials": trials, "ci95": stats.seed_interval(half, np.random.default_rng(0))}
    metrics = {"reports/metrics/evaluate/guide_pick-vgg16.json":
               {"by_distance": {"2.0": entry}, **({"drift_scale": drift} if drift is not None else {})}}
    return {"name": name, "params": params, "metrics": metrics}


def test_only_experiments_that_changed_evaluate_guide_pick_alone_count_and_more_trials_win():
    base = {"train.guide_pick.lr": 0.001, "evaluate.guide_pick.drift_scale": 1.0}
    rows = [_row("workspace", base, drift=1.0, trials=2),
            _row("drift-0", base | {"evaluate.guide_pick.drift_scale": 0.0}, drift=0.0, trials=4, rate=0.5),
            _row("lr-high", base | {"train.guide_pick.lr": 0.01, "evaluate.guide_pick.drift_scale": 0.0},
                 drift=0.0, trials=100, rate=0.0),  # another head: never mixed in, whatever its trials
            _row("drift-1-more", base, drift=1.0, trials=8, rate=0.25),
            _row("old", base)]  # metrics from before drift_scale was recorded
    found = sweeps.points(rows)
    assert {k: (e["trials"], name) for k, (e, name) in found.items()} == {("vgg16", 0.0, 2.0): (4, "drift-0"),
                                                                          ("vgg16", 1.0, 2.0): (8, "drift-1-more")}
    # the evaluate stage's own interval (over its training seeds and trials), not one made again from the counts
    assert found[("vgg16", 0.0, 2.0)][0]["ci95"] == rows[1]["metrics"][METRICS]["by_distance"]["2.0"]["ci95"]
    table = sweeps.table_rows(found)
    assert [(r["drift_scale"], r["2.0 m"], r["experiments"]) for r in table] == [(0.0, "2/4", "drift-0"),
                                                                                  (1.0, "2/8", "drift-1-more")]


def test_the_queued_command_lines_name_their_stages_and_refuse_unknown_pairs():
    (command,) = sweeps.queue_commands([2.0], ["guide_pick-vgg19"], [0.5, 2.0], ["profile=tiny"])
    assert command == ["dvc", "exp", "run", "--queue", "-n", "drift-2", "-S", "profile=tiny",
                       "-S", "evaluate.guide_pick.drift_scale=2.0", "-S", "evaluate.guide_pick.distances=[0.5,2.0]",
                       "evaluate@guide_pick-vgg19"]
    with pytest.raises(ParamsError, match="valid pairs are guide_pick-<backbone>"):
        sweeps.queue_commands([2.0], ["cobot_grasp-vgg19"], [0.5], [])


def test_the_figure_draws_points_at_all_or_none_of_the_trials(tmp_path):
    # an upper bound at 50/50 can be 1 - 1e-16 in floats: the bar below the point must not go negative
    rows = [_row("workspace", {}, drift=1.0, trials=50, rate=1.0), _row("drift-0", {}, drift=0.0, trials=50, rate=0.0)]
    sweeps.figure(sweeps.points(rows), tmp_path / "drift.png")
    assert (tmp_path / "drift.png").read_bytes()[:4] == b"\x89PNG"
