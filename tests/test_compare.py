"""The paired comparison of backbones: the seed-aware paired test with Holm's correction, the per-trial exact
McNemar test beside it, trials matched by training seed and trial."""
from __future__ import annotations

import pytest

from pickbench.core.errors import DataError
from pickbench.results import compare


def trials(successes: int, n: int) -> list[bool]:
    return [True] * successes + [False] * (n - successes)


def test_mcnemar_exact_counts_only_the_discordant_trials():
    # 6 trials where only b succeeded, none where only a did: p = 2 / 2**6
    a = [True] * 10 + [False] * 6
    b = [True] * 16
    assert compare.mcnemar_exact(a, b) == {"a_only": 0, "b_only": 6, "p": pytest.approx(2 / 64)}
    # 1 against 9 discordant: p = 2 (C(10,0) + C(10,1)) / 2**10
    a = [True] + [False] * 9 + [True] * 5
    b = [False] + [True] * 9 + [True] * 5
    assert compare.mcnemar_exact(a, b)["p"] == pytest.approx(22 / 1024)
    assert compare.mcnemar_exact([True, False], [True, False])["p"] == 1.0  # no discordant trial
    assert compare.mcnemar_exact([True, False], [False, True])["p"] == 1.0  # an even split


def test_holm_steps_down_and_stays_monotone():
    assert compare.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert compare.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])


# Three training seeds of 40 trials each. `lucky` is `weak` but for one seed whose heads succeeded everywhere: a gap
# that the trials alone call real and another training run would not repeat.
RESULTS = {"strong": [trials(40, 40)] * 3, "weak": [trials(24, 40)] * 3, "weak2": [trials(23, 40)] * 3,
           "lucky": [trials(40, 40), trials(24, 40), trials(24, 40)]}


def test_pairwise_marks_a_gap_that_holds_across_the_seeds_and_not_one_of_a_single_seed():
    rows = {(r["a"], r["b"]): r for r in compare.pairwise(RESULTS, "guide_pick")}
    assert rows[("strong", "weak")]["significant"] and rows[("strong", "weak2")]["significant"]
    assert not rows[("weak", "weak2")]["significant"]
    lucky = rows[("weak", "lucky")]
    assert (lucky["a_only"], lucky["b_only"]) == (0, 16)  # all in the lucky seed
    assert lucky["mcnemar_p_holm"] < compare.ALPHA  # per trial it looks real ...
    assert not lucky["significant"] and lucky["p_holm"] > 0.2  # ... but it does not hold across the seeds
    assert lucky["difference"] == pytest.approx(lucky["rate_a"] - lucky["rate_b"]) == pytest.approx(-16 / 120)
    assert lucky["ci_low"] <= lucky["difference"] <= lucky["ci_high"]
    assert (lucky["seeds"], lucky["trials"]) == (3, 120)


def test_pairwise_corrects_both_tests_by_holm_and_a_pair_s_p_does_not_depend_on_the_others():
    rows = compare.pairwise(RESULTS, "guide_pick")
    assert [r["p_holm"] for r in rows] == pytest.approx(compare.holm([r["p"] for r in rows]))
    assert [r["mcnemar_p_holm"] for r in rows] == pytest.approx(compare.holm([r["mcnemar_p"] for r in rows]))
    assert all(r["significant"] == (r["p_holm"] < compare.ALPHA) for r in rows)
    alone = compare.pairwise({k: RESULTS[k] for k in ("weak", "lucky")}, "guide_pick")[0]
    assert alone["p"] == next(r["p"] for r in rows if (r["a"], r["b"]) == ("weak", "lucky"))
    assert compare.paired(RESULTS["weak"], RESULTS["lucky"], "guide_pick weak lucky")["p"] == alone["p"]


def test_a_paired_test_refuses_outcomes_of_different_seeds_or_lengths():
    with pytest.raises(DataError, match="the same trials"):
        compare.mcnemar_exact([True, False, True], [True, False])
    with pytest.raises(DataError, match="the same seeds and trials"):
        compare.paired([trials(1, 2), trials(1, 2)], [trials(1, 2)], "x")
    with pytest.raises(DataError, match="the same seeds and trials"):
        compare.paired([trials(1, 2), trials(1, 2)], [trials(1, 2), trials(1, 3)], "x")


def _write(path, rows, header="seed,trial,distance,object,bearing_deg,outcome_projection"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + "\n" + "".join(",".join(map(str, row)) + "\n" for row in rows))


SCENES = [(0, 0, 0.5, "cube", 1.0), (0, 1, 1.0, "duck", 3.0), (1, 0, 0.5, "bar", 2.0), (1, 1, 1.0, "duck", 4.0)]


def test_outcomes_are_split_by_seed_in_trial_order_and_refuse_different_trials(tmp_path):
    plots = tmp_path / "reports" / "plots" / "evaluate"
    won = {"a": ["success", "dropped", "dropped", "success"], "b": ["lost_view", "success", "success", "success"]}
    for b, outcomes in won.items():  # written out of order: read back by (seed, trial)
        _write(plots / f"guide_pick-{b}.csv", [(*scene, o) for scene, o in reversed(list(zip(SCENES, outcomes)))])
    runs = {b: ("guide_pick", b, "projection") for b in won}
    assert compare.outcomes(tmp_path, runs) == {"a": [[True, False], [False, True]], "b": [[False, True], [True, True]]}
    # The same trial ids and scenes under another training seed are other trials.
    _write(plots / "guide_pick-c.csv", [(seed + 1, *rest, "success") for seed, *rest in SCENES])
    with pytest.raises(DataError, match="different trials"):
        compare.outcomes(tmp_path, {b: ("guide_pick", b, "projection") for b in ("a", "c")})
    _write(plots / "guide_pick-d.csv", [(*scene[:3], "cube", *scene[4:], "success") for scene in SCENES])
    with pytest.raises(DataError, match="different trials"):
        compare.outcomes(tmp_path, {b: ("guide_pick", b, "projection") for b in ("a", "d")})
    with pytest.raises(DataError, match="no column 'outcome_paper'"):
        compare.outcomes(tmp_path, {"a": ("guide_pick", "a", "paper")})
    with pytest.raises(DataError, match="is missing"):
        compare.outcomes(tmp_path, {"e": ("guide_pick", "e", "projection")})
    _write(plots / "guide_pick-f.csv", [])
    with pytest.raises(DataError, match="has no trials"):
        compare.outcomes(tmp_path, {"f": ("guide_pick", "f", "projection")})
    _write(plots / "guide_pick-g.csv", [scene[1:] + ("success",) for scene in SCENES],
           header="trial,distance,object,bearing_deg,outcome_projection")
    with pytest.raises(DataError, match="no seed column"):
        compare.outcomes(tmp_path, {"g": ("guide_pick", "g", "projection")})
