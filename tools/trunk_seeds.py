"""How much of a backbone's spread its random trunk adds: guide_pick on other seeded draws of random weights, as
DVC experiments.

    make trunk-seeds   # = python -m tools.trunk_seeds run: queue, run one at a time, then write the table

With random weights (no ImageNet file: the committed results) a backbone's success depends on two draws: the
trunk's weights and each head's training. The training seeds (train.seeds) measure the second. `run` queues one
experiment per backbone and trunk seed (`dvc exp run --queue -n trunk-<backbone>-<k> -S
backbones.<backbone>.trunk_seed=<k> evaluate@guide_pick-<backbone>`): the pair's features, its training seeds'
heads and their trials again on that draw of the trunk, nothing else. `table` lists the experiments with `dvc exp
show --json`, counts an experiment only where its params equal the workspace's but for one backbone's trunk_seed
(the workspace itself is trunk seed 0 of every backbone), and writes reports/sweeps/trunk_seeds.md and .csv: per
backbone and trunk seed the pooled success and each training seed's, and per backbone the spread of both draws.
"""
from __future__ import annotations

import json
import re
import statistics

from pickbench.core import store
from pickbench.core.errors import DataError, ParamsError
from pickbench.core.schema import CNN_BACKBONES
from pickbench.results.tables import INTERVAL, cell, seed_rates
from tools.sweeps import OUT, cli, dvc, experiments, queue_and_wait

BACKBONES = ("mobilenet_v2", "mnasnet1_0")  # light trunks of two families (vgg19 takes several times longer)
TRUNK_SEEDS = (1, 2)  # beside the committed draw 0: three draws per backbone
KEY = re.compile(r"^backbones\.(.+)\.trunk_seed$")


def queue_commands(backbones, trunk_seeds, sets=()) -> list[list[str]]:
    """The `dvc exp run --queue` command line of each backbone's experiment on each other trunk seed."""
    for name in backbones:
        if name not in CNN_BACKBONES:
            raise ParamsError(f"trunk-seed backbone {name!r}: valid are the CNN backbones "
                              f"{', '.join(CNN_BACKBONES)} (the pixels control has no weights to draw)")
    for k in trunk_seeds:
        if k < 1:
            raise ParamsError(f"trunk seed {k}: the committed draw is 0; give others, 1 or more")
    return [["dvc", "exp", "run", "--queue", "-n", f"trunk-{name}-{k}", *[a for kv in sets for a in ("-S", kv)],
             "-S", f"backbones.{name}.trunk_seed={k}", f"evaluate@guide_pick-{name}"]
            for name in backbones for k in trunk_seeds]


def draws(rows: list[dict]) -> dict[tuple[str, int], tuple[dict, str]]:
    """{(backbone, trunk seed): (its guide_pick evaluate metrics, experiment)} from the rows (sweeps.experiments)
    whose params equal the workspace's (rows[0]) but for at most one backbone's trunk_seed; the workspace (and
    any row equal to it) gives trunk seed 0 of every backbone; of two rows for one draw the one with more trials
    wins, of equals the first."""
    if not rows or rows[0]["name"] != "workspace":
        raise DataError("dvc exp show --json did not start with the workspace; is this the project's root?")
    base = rows[0]["params"]
    out = {}
    for row in rows:
        changed = {k for k in base.keys() | row["params"].keys() if base.get(k) != row["params"].get(k)}
        if len(changed) > 1 or changed and not KEY.match(next(iter(changed))):
            continue
        names = [KEY.match(next(iter(changed))).group(1)] if changed else [
            m.group(1) for k in base if (m := KEY.match(k))]
        for name in names:
            metrics = row["metrics"].get(f"reports/metrics/evaluate/guide_pick-{name}.json")
            if not metrics or "by_seed" not in metrics:
                continue
            key = (name, int(row["params"][f"backbones.{name}.trunk_seed"]))
            if key not in out or metrics["trials"] > out[key][0]["trials"]:
                out[key] = (metrics, row["name"])
    return out


def spread(found: dict, backbone: str) -> dict | None:
    """A backbone's spread in points over its trunk draws: the sd of their pooled rates, the mean sd of the
    training seeds' rates within a draw, and the trunk's own share, the pooled rates' variance less what the
    training seeds' alone would give it (sd_within^2 / seeds, floored at 0). None with fewer than two draws."""
    entries = [m for (b, _), (m, _) in sorted(found.items()) if b == backbone]
    if len(entries) < 2:
        return None
    pooled = [100 * m["success_rate"] for m in entries]
    within = [statistics.variance([100 * s["success_rate"] for s in m["by_seed"]]) if len(m["by_seed"]) > 1
              else 0.0 for m in entries]
    seeds = statistics.mean(len(m["by_seed"]) for m in entries)
    between = statistics.variance(pooled)
    trunk = max(0.0, between - statistics.mean(within) / seeds)
    return {"draws": len(entries), "sd_pooled": between ** 0.5, "sd_training": statistics.mean(within) ** 0.5,
            "sd_trunk": trunk ** 0.5}


def table_rows(found: dict) -> list[dict]:
    rows = []
    for (backbone, k), (m, name) in sorted(found.items()):
        rows.append({"backbone": backbone, "trunk_seed": k, "success_rate": m["success_rate"], "trials": m["trials"],
                     "ci_low": m["ci95"][0], "ci_high": m["ci95"][1],
                     "by_seed": seed_rates(m),
                     "weights": m.get("weights", ""), "experiment": name})
    return rows


def markdown(found: dict, rows: list[dict]) -> str:
    lines = ["# guide_pick: what the random trunk's draw adds", "",
             "Generated by `python -m tools.trunk_seeds table` from `dvc exp show --json`. Each row is one evaluate "
             "stage: a backbone's features on one seeded draw of random weights (`backbones.<name>.trunk_seed`; 0 "
             "is the committed draw), its training seeds' heads and their trials; an experiment counts only where "
             f"it changed that trunk seed alone. Pooled success with its {INTERVAL}, then each training seed's.", "",
             "| backbone | trunk seed | weights | success | per training seed (%) | experiment |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        entry = {"success_rate": r["success_rate"], "trials": r["trials"], "ci95": (r["ci_low"], r["ci_high"])}
        lines.append(f"| {r['backbone']} | {r['trunk_seed']} | {r['weights']} | {cell(entry, 1)} | {r['by_seed']} | "
                     f"{r['experiment']} |")
    lines += ["", "Spread in points: of the draws' pooled rates; of the training seeds' rates within a draw (mean "
              "sd); and the trunk's own, the pooled rates' variance less what the training seeds alone would give "
              "it. With a few draws these are rough.", "",
              "| backbone | trunk draws | sd of pooled rates | sd between training seeds | sd the trunk adds |",
              "|---|---|---|---|---|"]
    for backbone in sorted({b for b, _ in found}):
        s = spread(found, backbone)
        if s:
            lines.append(f"| {backbone} | {s['draws']} | {s['sd_pooled']:.1f} | {s['sd_training']:.1f} | "
                         f"{s['sd_trunk']:.1f} |")
    return "\n".join(lines) + "\n"


def table(commits: int = 1) -> list[dict]:
    """reports/sweeps/trunk_seeds.md and .csv from the experiments dvc shows of the last `commits` commits."""
    found = draws(experiments(json.loads(dvc("exp", "show", "--json", "--no-pager", "-n", str(commits)))))
    if not found:
        raise DataError("no guide_pick evaluate metrics with training seeds in the workspace or its experiments; "
                        "run `make repro` first, then `make trunk-seeds`")
    rows = table_rows(found)
    store.write_csv(OUT / "trunk_seeds.csv", rows)
    store.atomic_write_bytes(OUT / "trunk_seeds.md", markdown(found, rows).encode())
    return rows


def run(backbones, trunk_seeds, sets=()) -> list[dict]:
    """Queue the experiments (those not already there), run them one at a time, write the table."""
    queue_and_wait(queue_commands(backbones, trunk_seeds, sets), "trunk-seeds")
    return table()


def _options(parser) -> None:
    parser.add_argument("--backbones", nargs="+", default=BACKBONES)
    parser.add_argument("--trunk-seeds", type=int, nargs="+", default=TRUNK_SEEDS)


def main(argv=None) -> None:
    cli(argv, "python -m tools.trunk_seeds", _options, lambda a: run(a.backbones, a.trunk_seeds, a.sets), table,
        f"{OUT}/trunk_seeds.md")


if __name__ == "__main__":
    main()
