"""The report's sentences where success ties or a gap does not hold across training seeds, its per-seed cells,
figure data and the cobot variants' test (the whole report runs in test_pipeline)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pickbench.core import stats
from pickbench.core.errors import DataError
from pickbench.results import cobot_grasp, compare, report, tables


def trials(successes: int, n: int) -> list[bool]:
    return [True] * successes + [False] * (n - successes)


def entry(by_seed: list[list[bool]], **extra) -> dict:
    """An evaluate metrics entry as the evaluate stage writes it: stats.summary of the trials of each seed."""
    outcomes = ["success" if won else "missed" for seed in by_seed for won in seed]
    seeds = [k for k, seed in enumerate(by_seed) for _ in seed]
    return stats.summary(outcomes, seeds, np.random.default_rng(0), **extra)


# Three training seeds of 40 trials: `lucky` leads `steady` only through one seed's heads.
RESULTS = {"lucky": [trials(40, 40), trials(24, 40), trials(24, 40)], "steady": [trials(24, 40)] * 3,
           "pixels": [trials(10, 40)] * 3}


def test_tied_backbones_share_a_rank_and_an_equals_sign():
    rates = {"a": 0.9, "b": 0.8, "c": 0.8, "d": 0.5}
    assert tables.shared_ranks(rates) == {"a": 1, "b": 2, "c": 2, "d": 4}
    assert tables.order_text(["a", "b", "c", "d"], rates) == "a > b = c > d"


def test_the_ranking_sentence_says_what_differs_from_the_paper_and_what_the_seed_aware_test_separates():
    paper = ["b", "c", "a"]
    none = [{"a": x, "b": y, "significant": False} for x, y in (("a", "b"), ("a", "c"), ("b", "c"))]
    same_but_ties = report.ranking_lines(["b", "c", "a", "x"], {"b": 0.9, "c": 0.9, "a": 0.7, "x": 0.5}, none,
                                         paper, "the paper", random_weights=False)[0]
    assert "ours rank b = c > a" in same_but_ties and "the same order." in same_but_ties
    assert "separates 0 of the 3 pairs of the paper's backbones here." in same_but_ties
    tie_reversed = report.ranking_lines(["c", "b", "a", "x"], {"b": 0.9, "c": 0.9, "a": 0.7, "x": 0.5}, none,
                                        paper, "the paper", random_weights=False)[0]
    assert "the same order, but for ties." in tie_reversed  # c listed first only by the tie's order
    rates = {"a": 0.9, "b": 0.8, "c": 0.8, "x": 0.5}
    differs = report.ranking_lines(["a", "b", "c", "x"], rates, none, paper, "the paper", random_weights=True)[0]
    assert "the order differs. The paper's best, b, is rank 2 of 4 here; our best of its set is a." in differs
    assert "of the 2 ordered against the paper's order, none holds across the training seeds" in differs
    assert "random weights" in differs
    one = [dict(r, significant=(r["a"], r["b"]) == ("a", "c")) for r in none]
    real = report.ranking_lines(["a", "b", "c", "x"], rates, one, paper, "the paper", random_weights=False)[0]
    assert "separates 1 of the 3 pairs of the paper's backbones here: a > c; of the 2 ordered against the " \
           "paper's order, 1 holds across the training seeds." in real


def test_the_best_backbone_is_named_and_said_not_separable_when_its_lead_is_one_seed_s():
    pairs = compare.pairwise(RESULTS, "guide_pick")
    rates = {b: sum(map(sum, r)) / sum(map(len, r)) for b, r in RESULTS.items()}
    ranked = sorted(rates, key=lambda b: -rates[b])
    assert ranked[:2] == ["lucky", "steady"]
    gap = next(r for r in pairs if {r["a"], r["b"]} == {"lucky", "steady"})
    assert not gap["significant"] and gap["mcnemar_p_holm"] < compare.ALPHA  # real per trial, not across seeds
    text = report.best_lines("guide_pick", ranked, pairs, rates, 1)[0]
    assert text.startswith("**Best backbone (guide_pick).** lucky, at 73.3 % pooled success; the second, steady, ")
    assert f"does not separate them (adjusted {tables.p_text(gap['p_holm'])}): with 3 training seeds" in text
    steady = {"steady": RESULTS["steady"], "pixels": RESULTS["pixels"]}
    pairs = compare.pairwise(steady, "guide_pick")
    text = report.best_lines("guide_pick", ["steady", "pixels"], pairs, rates, 1)[0]
    assert f"holds across the training seeds (seed-aware test, adjusted {tables.p_text(pairs[0]['p_holm'])})" in text
    tied = report.best_lines("guide_pick", ["steady", "pixels"], pairs, {"steady": 0.5, "pixels": 0.5}, 1)[0]
    assert "steady and pixels tie for the highest pooled success (50.0 %)" in tied


def test_the_significance_matrix_and_the_control_follow_the_seed_aware_test():
    pairs = compare.pairwise(RESULTS, "guide_pick")
    rates = {b: sum(map(sum, r)) / sum(map(len, r)) for b, r in RESULTS.items()}
    ranked = ["lucky", "steady", "pixels"]
    lines = report.significance_lines("guide_pick", ranked, pairs, 1)
    text = "\n".join(lines)
    assert "two-level paired bootstrap" in text and "3 training seeds, 120 trials in all" in text
    assert "ignores training variation" in text
    matrix = "\n".join(line for line in lines if line.startswith("| lucky") or line.startswith("| steady"))
    assert matrix.count("**") == 2 * sum(r["significant"] for r in pairs) == 4
    lead = next(r for r in pairs if (r["a"], r["b"]) == ("lucky", "steady"))
    assert f"| lucky | +13.3, {tables.p_text(lead['p_holm'])} |" in matrix  # not bold: one seed's lead
    # Both beat the control on every seed: significant, and the control sentence says so.
    assert all(r["significant"] for r in pairs if "pixels" in (r["a"], r["b"]))
    control = report.control_lines("guide_pick", ranked, pairs, rates, 1)[0]
    assert "reached 25.0 % (rank 3 of 3). By the seed-aware test: significantly above it: lucky, steady." in control
    assert "Not distinguishable" not in control


def test_each_seed_s_rate_is_shown_in_seed_order():
    e = entry([trials(1, 3), trials(3, 3)])
    assert tables.seed_cell(e) == "33 / 100 %"
    assert tables.seeds_text(e) == "0 / 1"


def test_the_seeds_figure_plots_every_seed_of_every_backbone_in_rank_order(tmp_path):
    tasks = {task: {"evaluate": {b: entry(r) for b, r in RESULTS.items()}}
             for task in ("guide_pick", "cobot_grasp", "cobot_grasp_hard")}
    rows = report.seeds_figure(tasks, tmp_path / "seeds.png")
    assert (tmp_path / "seeds.png").read_bytes()[:4] == b"\x89PNG"
    table = pd.DataFrame(rows)
    assert len(table) == 3 * len(RESULTS) * 3
    guide = table[table["task"] == "guide_pick"]
    assert guide["backbone"].drop_duplicates().tolist() == ["lucky", "steady", "pixels"]
    for row in guide.itertuples():
        won = RESULTS[row.backbone][row.seed]
        assert row.success_rate == pytest.approx(sum(won) / len(won)) and row.trials == len(won)
        e = tasks["guide_pick"]["evaluate"][row.backbone]
        assert (row.pooled_success_rate, row.pooled_ci_low, row.pooled_ci_high) == (e["success_rate"], *e["ci95"])


def test_the_learning_curve_is_the_mean_over_the_training_seeds(tmp_path):
    folder = tmp_path / "reports" / "plots" / "train" / "cobot_grasp-vgg16"
    accuracy = {0: [0.0, 0.2, 0.4], 3: [0.2, 0.2, 1.0]}
    for seed, values in accuracy.items():
        (folder / f"seed{seed}").mkdir(parents=True)
        pd.DataFrame({"session": [1, 1, 2], "episode": [5, 10, 5], "loss": 0.1, "accuracy": values,
                      "epsilon": 0.5}).to_csv(folder / f"seed{seed}" / "projection-rotation.csv", index=False)
    train = {"seeds": [0, 3], "head": "projection-rotation"}
    curve = cobot_grasp.mean_curve(tmp_path, "cobot_grasp", "vgg16", train)
    assert curve[["session", "episode"]].values.tolist() == [[1, 5], [1, 10], [2, 5]]
    assert curve["accuracy"].tolist() == pytest.approx(np.mean(list(accuracy.values()), axis=0))
    with pytest.raises(DataError, match="seed1/projection-rotation.csv is missing"):
        cobot_grasp.mean_curve(tmp_path, "cobot_grasp", "vgg16", train | {"seeds": [0, 1]})


def test_the_variants_are_compared_by_the_seed_aware_test_with_holm_over_the_backbones(tmp_path):
    # Per backbone and variant, three training seeds of 30 scenes (20 seen, 10 unseen): `steady` loses a third of
    # its successes in the harder scenes on every seed, `lucky` only on one.
    sets = ["seen"] * 20 + ["unseen"] * 10
    runs = {("cobot_grasp", "steady"): [trials(30, 30)] * 3, ("cobot_grasp_hard", "steady"): [trials(10, 30)] * 3,
            ("cobot_grasp", "lucky"): [trials(30, 30)] * 3,
            ("cobot_grasp_hard", "lucky"): [trials(5, 30), trials(30, 30), trials(30, 30)]}
    metrics = {"cobot_grasp": {"evaluate": {}}, "cobot_grasp_hard": {"evaluate": {}}}
    for (task, b), by_seed in runs.items():
        rows = [{"seed": seed, "episode": i, "object_set": sets[i], "objects": 1 + i % 3,
                 "projection-rotation_outcome": "success" if won else "dropped"}
                for seed, scenes in enumerate(by_seed) for i, won in enumerate(scenes)]
        path = tmp_path / "reports" / "plots" / "evaluate" / f"{task}-{b}.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(rows).to_csv(path, index=False)
        metrics[task]["evaluate"][b] = entry(by_seed, by_object_set=sets * 3) | {"head": "projection-rotation"}
    lines, rows = cobot_grasp.variants_lines(tmp_path, metrics["cobot_grasp"], metrics["cobot_grasp_hard"], 1)
    by = {r["backbone"]: r for r in rows}
    assert [r["p_holm"] for r in rows] == pytest.approx(compare.holm([r["p"] for r in rows]))
    assert by["steady"]["significant"] and by["steady"]["change"] == pytest.approx(-20 / 30)
    assert not by["lucky"]["significant"] and by["lucky"]["mcnemar_p_holm"] < compare.ALPHA
    assert (by["lucky"]["plain_only"], by["lucky"]["hard_only"]) == (25, 0)
    table = "\n".join(lines)
    assert f"| **-66.7 ({tables.p_text(by['steady']['p_holm'])})** |" in table
    assert f"| -27.8 ({tables.p_text(by['lucky']['p_holm'])}) |" in table
