"""Success rates and their intervals (Wilson's, and the two-level bootstrap over training seeds and trials), and the
paired bootstrap test between two heads run on the same trials."""
from __future__ import annotations

import numpy as np
import pytest

from pickbench.core import stats


def trials(successes: int, n: int) -> list[bool]:
    return [True] * successes + [False] * (n - successes)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_wilson_intervals_are_the_textbook_s():
    # Wilson (1927) at z = 1.96: the values any statistics table gives.
    assert stats.wilson(2, 4) == pytest.approx([0.1500, 0.8500], abs=1e-4)
    assert stats.wilson(0, 10) == pytest.approx([0.0, 0.27753], abs=1e-4)
    assert stats.wilson(10, 10) == pytest.approx([0.72247, 1.0], abs=1e-4)
    assert stats.wilson(45, 50) == pytest.approx([0.78640, 0.95653], abs=1e-4)
    assert stats.wilson(0, 0) == [0.0, 1.0]  # no trials: nothing known


@pytest.mark.parametrize("by_seed", [[trials(20, 20), trials(0, 20)], [trials(3, 10), trials(9, 30), trials(7, 7)],
                                     [trials(13, 40), trials(17, 40), trials(15, 40), trials(30, 40)]])
def test_the_seed_interval_holds_the_pooled_rate(by_seed):
    pooled = sum(map(sum, by_seed)) / sum(map(len, by_seed))
    low, high = stats.seed_interval(by_seed, rng())
    assert 0.0 <= low < pooled < high <= 1.0


def test_one_seed_gives_the_wilson_interval_of_its_trials_and_no_trials_nothing_known():
    assert stats.seed_interval([trials(7, 13)], rng()) == stats.wilson(7, 13)
    assert stats.seed_interval([trials(7, 13), []], rng()) == stats.wilson(7, 13)  # a seed with no trials: left out
    assert stats.seed_interval([], rng()) == [0.0, 1.0]
    assert stats.seed_interval([[], []], rng()) == [0.0, 1.0]


def test_seeds_that_disagree_widen_the_interval_beyond_the_trials_alone():
    # Both have 20 of 40 trials succeeding; only the split between the two seeds differs.
    agree = stats.seed_interval([trials(10, 20), trials(10, 20)], rng())
    disagree = stats.seed_interval([trials(20, 20), trials(0, 20)], rng())
    pooled = stats.wilson(20, 40)
    assert agree == pytest.approx(pooled, abs=0.01)  # no training variation: the trials' interval
    assert disagree[0] < pooled[0] - 0.15 and disagree[1] > pooled[1] + 0.15
    assert disagree[1] - disagree[0] > 2.5 * (pooled[1] - pooled[0])


def test_the_interval_never_gets_narrower_than_the_trials_alone_allow():
    for by_seed in ([trials(5, 30), trials(6, 30), trials(5, 30)], [trials(1, 8), trials(9, 12), trials(4, 20)]):
        low, high = stats.seed_interval(by_seed, rng())
        s, n = sum(map(sum, by_seed)), sum(map(len, by_seed))
        wilson_low, wilson_high = stats.wilson(s, n)
        assert high - low >= wilson_high - wilson_low - 1e-12


def test_the_interval_does_not_collapse_at_all_or_nothing():
    low, high = stats.seed_interval([trials(20, 20)] * 3, rng())
    assert high == 1.0 and low < 0.97 and [low, high] == stats.wilson(60, 60)
    low, high = stats.seed_interval([trials(0, 20)] * 3, rng())
    assert low == 0.0 and high > 0.03
    low, high = stats.seed_interval([trials(20, 20), trials(19, 20), trials(20, 20)], rng())
    assert low < stats.wilson(59, 60)[0] and high < 1.0


def test_the_same_generator_seed_gives_the_same_interval():
    by_seed = [trials(12, 20), trials(3, 20), trials(17, 20)]
    assert stats.seed_interval(by_seed, rng(5)) == stats.seed_interval(by_seed, rng(5))
    assert stats.seed_interval(by_seed, rng(5)) != stats.seed_interval(by_seed, rng(6))  # it does draw from it


def test_a_summary_counts_successes_failures_each_seed_and_each_grouping():
    outcomes = ["success", "collision", "success", "lost_view", "collision", "success", "success", "collision"]
    seeds = [1, 1, 1, 1, 0, 0, 0, 0]
    distance = [0.5, 0.5, 1.0, 1.0, 1.5, 0.5, 1.0, 1.0]
    out = stats.summary(outcomes, seeds, rng(3), by_distance=distance)
    assert out["success_rate"] == pytest.approx(0.5) and out["trials"] == 8
    assert out["failures"] == {"collision": 3, "lost_view": 1}
    assert out["by_seed"] == [{"seed": 0, "success_rate": 0.5, "trials": 4}, {"seed": 1, "success_rate": 0.5, "trials": 4}]
    assert list(out["by_distance"]) == [0.5, 1.0, 1.5]
    assert {k: (v["success_rate"], v["trials"]) for k, v in out["by_distance"].items()} == {
        0.5: (2 / 3, 3), 1.0: (0.5, 4), 1.5: (0.0, 1)}
    # Every interval is the seed interval of its trials split by seed (seed 0 first), drawn in order from the rng.
    again = rng(3)
    assert out["ci95"] == stats.seed_interval([[False, True, True, False], [True, False, True, False]], again)
    assert out["by_distance"][0.5]["ci95"] == stats.seed_interval([[True], [True, False]], again)
    assert out["by_distance"][1.5]["ci95"] == stats.wilson(0, 1)  # one seed drew it: its Wilson interval
    assert out == stats.summary(outcomes, seeds, rng(3), by_distance=distance)


def test_a_summary_needs_a_seed_for_every_outcome():
    with pytest.raises(ValueError):
        stats.summary(["success", "collision"], [0], rng())


def test_identical_heads_differ_by_nothing():
    same = [trials(12, 40), trials(30, 40), trials(0, 40)]
    out = stats.paired_difference(same, same, rng())
    assert out == {"difference": 0.0, "ci95": [0.0, 0.0], "p": 1.0, "resamples": 10_000}


def test_a_head_better_on_every_seed_is_found_better():
    out = stats.paired_difference([trials(40, 40)] * 3, [trials(5, 40)] * 3, rng())
    assert out["difference"] == pytest.approx(35 / 40)
    assert out["p"] < 0.01 and out["p"] > 0  # never 0: about 1 / resamples at the least
    assert 0 < out["ci95"][0] < 35 / 40 < out["ci95"][1]


def test_the_pairing_of_trials_is_kept():
    # b's successes are a's and a has 4 more on every seed: a small gain, but one seen on every trial pair.
    # Unpaired, 24 / 40 against 20 / 40 on each seed would be nowhere near significant.
    a = [trials(24, 40)] * 3
    b = [trials(20, 40)] * 3
    out = stats.paired_difference(a, b, rng())
    assert out["difference"] == pytest.approx(0.1)
    assert out["p"] < 0.01 and out["ci95"][0] > 0
    assert stats.paired_difference(b, a, rng())["difference"] == pytest.approx(-0.1)
    # The same rates with b's successes on the trials a failed: disagreement on most pairs, no longer clear.
    apart = stats.paired_difference(a, [list(reversed(seed)) for seed in b], rng())
    assert apart["difference"] == pytest.approx(0.1) and apart["p"] > 0.1 and apart["ci95"][0] < 0


def test_a_head_better_on_one_seed_and_worse_on_another_is_not_found_better():
    even = stats.paired_difference([trials(30, 40), trials(10, 40)], [trials(10, 40), trials(30, 40)], rng())
    assert even["difference"] == 0.0 and even["p"] > 0.9 and even["ci95"][0] < 0 < even["ci95"][1]
    # Ahead overall, 0.15 on 120 trial pairs (which trials alone would call certain), but only thanks to one seed.
    lucky = stats.paired_difference([trials(38, 40), trials(10, 40), trials(20, 40)],
                                    [trials(5, 40), trials(25, 40), trials(20, 40)], rng())
    assert lucky["difference"] == pytest.approx(0.15)
    assert lucky["p"] > 0.3 and lucky["ci95"][0] < 0 < lucky["ci95"][1]


def test_the_paired_difference_is_deterministic_for_a_generator_seed():
    a, b = [trials(30, 40), trials(22, 40)], [trials(25, 40), trials(26, 40)]
    assert stats.paired_difference(a, b, rng(9)) == stats.paired_difference(a, b, rng(9))


def test_paired_heads_need_the_same_trials():
    with pytest.raises(ValueError, match="seed 1"):
        stats.paired_difference([trials(3, 5), trials(3, 5)], [trials(3, 5), trials(3, 4)], rng())
    with pytest.raises(ValueError):
        stats.paired_difference([trials(3, 5)], [trials(3, 5), trials(3, 5)], rng())
