"""Whether two backbones really differ: their outcomes on the same trials, split by training seed, a paired test
whose null includes the training variation, Holm's correction.

Every pair of a task is trained with the same training seeds, and trial i of seed s is the same scene for every
backbone, so two backbones' results are paired binary outcomes within each seed. The test is
stats.paired_difference: a two-level paired bootstrap (training seeds, then the trials within each, the same draws
for both backbones), so a gap counts only if it holds across training runs, not just across trials. With eight
backbones (the pixels control among them) there are 28 pairs per task, so the p-values are corrected for multiple
comparisons by Holm's step-down method. The exact McNemar test on the pooled trials rides along (columns mcnemar_*,
a_only, b_only) as a per-trial view only: it treats the trials as the only source of variation and ignores how
much another training run would change, so it finds gaps that a new seed may not repeat.
"""
from __future__ import annotations

import math
from itertools import chain, combinations
from pathlib import Path

from pickbench.core import seeding, stats
from pickbench.core.errors import DataError
from pickbench.tasks import FAMILY

ALPHA = 0.05  # family-wise error rate per task, after Holm's correction
# The report's params have no seed: its bootstrap draws are seeded by what they test (seeding.rng(SEED, "report",
# name)), so a pair's p-value is the same whatever else the report compares.
SEED = 0

# Per task: the per-trial CSV's trial column (numbered within each training seed), the columns that name the
# trial's scene (the same on every backbone's run when the trials are the same), and the evaluated head's
# outcome column.
TRIALS = {
    "guide_pick": {"trial": "trial", "scene": ["distance", "object", "bearing_deg"],
                   "outcome": lambda head: f"outcome_{head}"},
    "cobot_grasp": {"trial": "episode", "scene": ["object_set", "objects"],
                    "outcome": lambda head: f"{head}_outcome"},
}


def trials(root: Path, task: str, backbone: str):
    """evaluate@<task>-<backbone>'s per-trial table, sorted by training seed, then trial."""
    import pandas as pd

    path = Path(root) / "reports" / "plots" / "evaluate" / f"{task}-{backbone}.csv"
    if not path.exists():
        raise DataError(f"{path} is missing; rerun evaluate@{task}-{backbone} (dvc repro)")
    table = pd.read_csv(path)
    if "seed" not in table:
        raise DataError(f"{path} has no seed column (a table from before training seeds); rerun "
                        f"evaluate@{task}-{backbone} (dvc repro)")
    table = table.sort_values(["seed", TRIALS[FAMILY[task]]["trial"]], kind="stable").reset_index(drop=True)
    if table.empty:
        raise DataError(f"{path} has no trials; rerun evaluate@{task}-{backbone} with evaluate trials above 0")
    return table


def outcomes(root: Path, runs: dict[str, tuple[str, str, str]]) -> dict[str, list[list[bool]]]:
    """Per run (label -> (task, backbone, evaluated head)), the success of each trial of its evaluation, one list
    per training seed (ascending), each in trial order; stops unless every run ran the same trials (same seeds,
    same trial ids, same scenes), or the pairing means nothing."""
    out, reference = {}, None
    for label, (task, backbone, head) in runs.items():
        spec = TRIALS[FAMILY[task]]
        table = trials(root, task, backbone)
        scene = table[["seed", spec["trial"], *spec["scene"]]]
        if reference is None:
            reference = (label, scene)
        elif not scene.equals(reference[1]):
            raise DataError(f"{label} and {reference[0]} were evaluated on different trials (training seeds, trial "
                            f"ids or scenes), so they cannot be compared trial by trial; rerun both evaluate "
                            f"stages with the same evaluate and train.seeds params")
        column = spec["outcome"](head)
        if column not in table:
            raise DataError(f"{task}-{backbone}'s per-trial table has no column {column!r}; rerun "
                            f"evaluate@{task}-{backbone}")
        won = table[column] == "success"
        out[label] = [won[table["seed"] == seed].tolist() for seed in sorted(table["seed"].unique())]
    return out


def mcnemar_exact(a: list[bool], b: list[bool]) -> dict:
    """Two-sided exact McNemar test of paired binary outcomes: the binomial test of the discordant trials."""
    if len(a) != len(b):
        raise DataError(f"paired outcomes of {len(a)} and {len(b)} trials: a paired test needs the same trials")
    a_only = sum(x and not y for x, y in zip(a, b))
    b_only = sum(y and not x for x, y in zip(a, b))
    n = a_only + b_only
    tail = sum(math.comb(n, k) for k in range(min(a_only, b_only) + 1)) / 2 ** n if n else 1.0
    return {"a_only": a_only, "b_only": b_only, "p": min(1.0, 2 * tail)}


def holm(pvalues: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input's order (family-wise error control)."""
    order = sorted(range(len(pvalues)), key=lambda i: pvalues[i])
    adjusted, running = [0.0] * len(pvalues), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(pvalues) - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def paired(a: list[list[bool]], b: list[list[bool]], name: str) -> dict:
    """Two runs on the same trials, each split by training seed: pooled success of each, the seed-aware test of
    a minus b (difference, its 95 % interval, p) from a generator of its own (`name`), and the per-trial exact
    McNemar test of the pooled trials (a_only, b_only, mcnemar_p), which ignores training variation."""
    if len(a) != len(b) or any(len(x) != len(y) for x, y in zip(a, b)):
        raise DataError(f"{name}: paired outcomes of {list(map(len, a))} and {list(map(len, b))} trials per seed: "
                        f"a paired test needs the same seeds and trials")
    test = stats.paired_difference(a, b, seeding.rng(SEED, "report", name))
    pooled_a, pooled_b = list(chain.from_iterable(a)), list(chain.from_iterable(b))
    mcnemar = mcnemar_exact(pooled_a, pooled_b)
    return {"rate_a": sum(pooled_a) / len(pooled_a), "rate_b": sum(pooled_b) / len(pooled_b),
            "difference": test["difference"], "ci_low": test["ci95"][0], "ci_high": test["ci95"][1],
            "p": test["p"], "resamples": test["resamples"], "seeds": len(a), "trials": len(pooled_a),
            "a_only": mcnemar["a_only"], "b_only": mcnemar["b_only"], "mcnemar_p": mcnemar["p"]}


def pairwise(results: dict[str, list[list[bool]]], task: str) -> list[dict]:
    """Every pair of backbones (outcomes by seed, as `outcomes` gives them): `paired`'s rates and tests, with
    Holm over the pairs for both; `significant` follows the seed-aware test's adjusted p (p_holm) alone."""
    rows = [{"a": a, "b": b, **paired(results[a], results[b], f"{task} {a} {b}")}
            for a, b in combinations(results, 2)]
    for row, adjusted, mcnemar in zip(rows, holm([r["p"] for r in rows]), holm([r["mcnemar_p"] for r in rows])):
        row |= {"p_holm": adjusted, "significant": adjusted < ALPHA, "mcnemar_p_holm": mcnemar}
    return rows
