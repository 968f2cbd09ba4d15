"""The trunk-seed table: which experiments count as another draw of a backbone's trunk, and the spread it reports."""
from __future__ import annotations

import statistics

import pytest

from pickbench.core.errors import DataError, ParamsError
from tools import trunk_seeds

BASE = {"backbones.vgg19.trunk_seed": 0, "backbones.mobilenet_v2.trunk_seed": 0, "train.guide_pick.lr": 0.001}


def _metrics(rates: list[float], trials: int = 10) -> dict:
    """A guide_pick evaluate file as the stage writes it: each training seed's rate on `trials` trials."""
    pooled = sum(rates) / len(rates)
    return {"success_rate": pooled, "trials": trials * len(rates), "ci95": [pooled - 0.1, pooled + 0.1],
            "weights": "random", "by_seed": [{"seed": s, "success_rate": r, "trials": trials}
                                             for s, r in enumerate(rates)]}


def _row(name, params, **by_backbone):
    return {"name": name, "params": params,
            "metrics": {f"reports/metrics/evaluate/guide_pick-{b}.json": m for b, m in by_backbone.items()}}


def test_only_experiments_that_changed_one_trunk_seed_count():
    rows = [_row("workspace", BASE, vgg19=_metrics([0.5, 0.7]), mobilenet_v2=_metrics([0.2, 0.4])),
            _row("trunk-vgg19-1", BASE | {"backbones.vgg19.trunk_seed": 1}, vgg19=_metrics([0.9, 0.9])),
            _row("lr-high", BASE | {"train.guide_pick.lr": 0.01}, vgg19=_metrics([0.0, 0.0])),  # another head
            _row("both", BASE | {"backbones.vgg19.trunk_seed": 2, "backbones.mobilenet_v2.trunk_seed": 2},
                 vgg19=_metrics([0.1, 0.1])),  # two trunks at once: neither draw is alone
            _row("trunk-vgg19-1-more", BASE | {"backbones.vgg19.trunk_seed": 1}, vgg19=_metrics([0.3, 0.3], 20))]
    found = trunk_seeds.draws(rows)
    assert {k: name for k, (_, name) in found.items()} == {("vgg19", 0): "workspace", ("mobilenet_v2", 0): "workspace",
                                                           ("vgg19", 1): "trunk-vgg19-1-more"}  # more trials win
    with pytest.raises(DataError, match="did not start with the workspace"):
        trunk_seeds.draws(rows[1:])


def test_the_spread_separates_the_trunk_s_draw_from_the_training_seeds():
    # Three draws whose training seeds agree (sd 0 within): all of the pooled rates' spread is the trunk's.
    found = {("vgg19", k): (_metrics([r, r]), f"e{k}") for k, r in enumerate((0.2, 0.5, 0.8))}
    s = trunk_seeds.spread(found, "vgg19")
    assert s["draws"] == 3 and s["sd_training"] == 0.0
    assert s["sd_pooled"] == pytest.approx(statistics.stdev([20, 50, 80])) == pytest.approx(s["sd_trunk"])
    # Draws with the same pooled rate and training seeds far apart: the trunk adds nothing.
    found = {("vgg19", k): (_metrics([0.2, 0.8]), f"e{k}") for k in range(3)}
    s = trunk_seeds.spread(found, "vgg19")
    assert s["sd_pooled"] == 0.0 and s["sd_trunk"] == 0.0
    assert s["sd_training"] == pytest.approx(statistics.stdev([20, 80]))
    assert trunk_seeds.spread({("vgg19", 0): (_metrics([0.5]), "w")}, "vgg19") is None  # one draw: no spread


def test_the_table_lists_every_draw_and_the_queue_names_one_backbone_s_trunk_seed():
    found = {("vgg19", 0): (_metrics([0.5, 0.7]), "workspace"), ("vgg19", 1): (_metrics([0.9, 1.0]), "trunk-vgg19-1")}
    rows = trunk_seeds.table_rows(found)
    assert [(r["trunk_seed"], r["by_seed"], r["experiment"]) for r in rows] == [(0, "50 / 70", "workspace"),
                                                                                (1, "90 / 100", "trunk-vgg19-1")]
    text = trunk_seeds.markdown(found, rows)
    assert "| vgg19 | 1 | random | 19/20 = 95.0 %" in text and "| vgg19 | 2 |" in text  # the spread's row
    (command,) = trunk_seeds.queue_commands(["vgg19"], [1], ["profile=tiny"])
    assert command == ["dvc", "exp", "run", "--queue", "-n", "trunk-vgg19-1", "-S", "profile=tiny",
                       "-S", "backbones.vgg19.trunk_seed=1", "evaluate@guide_pick-vgg19"]
    with pytest.raises(ParamsError, match="no weights to draw"):
        trunk_seeds.queue_commands(["pixels"], [1])
    with pytest.raises(ParamsError, match="the committed draw is 0"):
        trunk_seeds.queue_commands(["vgg19"], [0])
