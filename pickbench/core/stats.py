"""Small statistics for success rates, with the variation between training seeds in their intervals and tests."""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def wilson(successes: int, trials: int, z: float = 1.959964) -> list[float]:
    """The Wilson score interval (95 % by default) of a binomial rate: [low, high]."""
    if trials == 0:
        return [0.0, 1.0]
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return [max(0.0, centre - half), min(1.0, centre + half)]


def _counts(successes_by_seed: Sequence[Sequence[bool]]) -> tuple[np.ndarray, np.ndarray]:
    """Successes and trials per seed, seeds without trials left out (a group a seed never drew)."""
    s = np.array([sum(map(bool, trials)) for trials in successes_by_seed], dtype=np.int64)
    n = np.array([len(trials) for trials in successes_by_seed], dtype=np.int64)
    return s[n > 0], n[n > 0]


def seed_interval(successes_by_seed: Sequence[Sequence[bool]], rng: np.random.Generator,
                  resamples: int = 10_000) -> list[float]:
    """The 95 % interval of the pooled success rate (all successes / all trials) with the training variation in it.

    A two-level bootstrap (seeds with replacement, then each chosen seed's trials with replacement, the latter as
    Binomial(n, s/n)) gives the variance of the pooled rate; its ratio to the binomial variance of the pooled trials
    is Kish's design effect, floored at 1 (training variation only widens), and the Wilson interval of the
    n / deff effective trials is returned, so that it does not collapse at 0 % or 100 % as a percentile one would.
    One seed: the Wilson interval of its trials. No trials: [0, 1]."""
    s, n = _counts(successes_by_seed)
    if len(n) == 0:
        return [0.0, 1.0]
    total = int(n.sum())
    p = s.sum() / total
    if len(n) == 1:
        return wilson(int(s[0]), total)
    picked = rng.integers(len(n), size=(resamples, len(n)))
    pooled = rng.binomial(n[picked], (s / n)[picked]).sum(axis=1) / n[picked].sum(axis=1)
    v0 = p * (1 - p) / total
    deff = max(1.0, pooled.var() / v0) if v0 > 0 else 1.0
    return [float(v) for v in wilson(p * total / deff, total / deff)]


def rate(successes_by_seed: Sequence[Sequence[bool]], rng: np.random.Generator) -> dict:
    """One pooled success rate over the seeds' trials, its trials and its seed_interval."""
    s, n = _counts(successes_by_seed)
    return {"success_rate": float(s.sum() / n.sum()) if n.sum() else 0.0, "trials": int(n.sum()),
            "ci95": seed_interval(successes_by_seed, rng)}


def summary(outcomes: list[str], seeds: list[int], rng: np.random.Generator, **groupings: list) -> dict:
    """Success with its seed_interval, the failures by reason, the success of each training seed (seeds[i] is the
    seed whose head ran trial i; ascending) and for every grouping (a name and one label per trial: by_object=[...])
    the success among the trials of each label, labels in sorted order, each interval over that label's seeds."""
    if len(seeds) != len(outcomes) or any(len(labels) != len(outcomes) for labels in groupings.values()):
        raise ValueError("summary needs one seed and one label of every grouping per outcome")
    order = sorted(set(seeds))

    def by_seed(keep: list[bool]) -> list[list[bool]]:
        return [[o == "success" for o, at, k in zip(outcomes, seeds, keep) if k and at == seed] for seed in order]

    everything = by_seed([True] * len(outcomes))
    out = {**rate(everything, rng),
           "failures": {reason: outcomes.count(reason) for reason in sorted(set(outcomes) - {"success"})},
           "by_seed": [{"seed": int(seed), "success_rate": sum(trials) / len(trials), "trials": len(trials)}
                       for seed, trials in zip(order, everything)]}
    for name, labels in groupings.items():
        out[name] = {label: rate(by_seed([at == label for at in labels]), rng) for label in sorted(set(labels))}
    return out


def paired_difference(a_by_seed: Sequence[Sequence[bool]], b_by_seed: Sequence[Sequence[bool]],
                      rng: np.random.Generator, resamples: int = 10_000) -> dict:
    """Pooled success of a minus that of b, two heads run on the same trials (trial i of seed k is one scene).

    A percentile bootstrap test whose null includes the training variation: the same seeds are drawn for a and b,
    then within each the same trials (multinomial over both / only a / only b / neither), so the pairing is kept.
    With few seeds it is approximate. p = min(1, 2 * min of the shares of resampled differences <= 0 and >= 0),
    each share counted as (hits + 1) / (resamples + 1), so p is never 0: the smallest it gives is
    2 / (resamples + 1), i.e. of the order of 1 / resamples."""
    if len(a_by_seed) != len(b_by_seed):
        raise ValueError(f"a has {len(a_by_seed)} seeds, b has {len(b_by_seed)}")
    kinds = []
    for seed, (a, b) in enumerate(zip(a_by_seed, b_by_seed)):
        if len(a) != len(b):
            raise ValueError(f"seed {seed}: a has {len(a)} trials, b has {len(b)}; paired trials must match")
        a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
        kinds.append([np.sum(a & b), np.sum(a & ~b), np.sum(~a & b), np.sum(~a & ~b)])
    counts = np.array(kinds, dtype=np.int64).reshape(-1, 4)
    counts = counts[counts.sum(axis=1) > 0]
    if len(counts) == 0:
        return {"difference": 0.0, "ci95": [-1.0, 1.0], "p": 1.0, "resamples": resamples}
    n = counts.sum(axis=1)
    difference = float((counts[:, 1].sum() - counts[:, 2].sum()) / n.sum())
    picked = rng.integers(len(n), size=(resamples, len(n)))
    drawn = rng.multinomial(n[picked], (counts / n[:, None])[picked])
    resampled = (drawn[..., 1] - drawn[..., 2]).sum(axis=1) / n[picked].sum(axis=1)
    share = min(np.sum(resampled <= 0), np.sum(resampled >= 0))
    return {"difference": difference, "ci95": [float(v) for v in np.percentile(resampled, [2.5, 97.5])],
            "p": float(min(1.0, 2 * (share + 1) / (resamples + 1))), "resamples": resamples}
