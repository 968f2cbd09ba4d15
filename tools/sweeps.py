"""guide_pick beyond the paper, as DVC experiments: success against wheel drift, and from 2.0 m.

    make sweeps        # = python -m tools.sweeps run: queue, run one at a time, then write the table

`run` queues one experiment per drift scale (`dvc exp run --queue -n drift-<scale> -S
evaluate.guide_pick.drift_scale=<scale> -S evaluate.guide_pick.distances=[...] <evaluate stages>`), starts the
queue with one worker (`dvc queue start -j 1`: one stage already takes both cores) and waits for it. The drift
scale multiplies guide_pick.drift in the trials only, so an experiment reruns only the evaluate stages it
names: no demos, features or training. `table` (run's last step) lists the experiments with `dvc exp show
--json`, reads each one's guide_pick evaluate metrics files from its commit (they are stage outputs, not DVC
metrics: `dvc exp show` leaves them out) and writes reports/sweeps/: README.md, sweeps.csv and drift.png.

Every point is one evaluate stage's metrics, which record the drift scale they ran with. Only experiments
whose params equal the workspace's, evaluate.guide_pick aside, are counted, so an experiment that changed a
head or the data never mixes in; where two give the same point, the one with more trials is kept.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

from pickbench.core import store
from pickbench.core.errors import DataError, ParamsError
from pickbench.core.schema import BACKBONES
from pickbench.results.tables import cell, plt, save_figure  # matplotlib without a display, as the report draws

DRIFTS = (0.0, 1.0, 2.0, 3.0)  # 1.0 again, for 2.0 m (its other distances repeat the workspace's trials)
DISTANCES = (0.5, 1.0, 1.5, 2.0)
PAIRS = ("guide_pick-densenet121", "guide_pick-vgg19")  # the last repro's best, and paper 1's; about 20 min
SWEPT = "evaluate.guide_pick."  # the only params a sweep experiment may change
EVALUATE = "reports/metrics/evaluate"
METRICS = re.compile(r"reports/metrics/evaluate/guide_pick-(.+)\.json$")
OUT = Path("reports") / "sweeps"


def flat(tree: dict, prefix: str = "") -> dict:
    """{"a": {"b": 1}} -> {"a.b": 1}."""
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out |= flat(value, f"{prefix}{key}.")
        else:
            out[f"{prefix}{key}"] = value
    return out


def evaluate_metrics(rev: str) -> dict:
    """{path: metrics} of the guide_pick evaluate files at a commit or experiment, or on disk for the workspace."""
    if rev == "workspace":
        return {str(p): json.loads(p.read_text()) for p in sorted(Path(EVALUATE).glob("guide_pick-*.json"))}
    listed = command("git", "ls-tree", "-r", "--name-only", rev, f"{EVALUATE}/").split()
    return {path: json.loads(command("git", "show", f"{rev}:{path}")) for path in listed if METRICS.search(path)}


def experiments(shown: list) -> list[dict]:
    """Every row of `dvc exp show --json` (workspace, baselines, their experiments): name, params, and the
    guide_pick evaluate metrics at that row."""
    rows = []

    def visit(entry: dict) -> None:
        data = entry.get("data") or {}
        if data and not entry.get("error"):
            rev = entry["rev"]
            rows.append({"name": entry.get("name") or (rev if rev == "workspace" else rev[:7]),
                         "params": flat(data.get("params", {}).get("params.yaml", {}).get("data", {})),
                         "metrics": evaluate_metrics(rev)})
        for group in entry.get("experiments") or []:
            for child in group.get("revs", []):
                visit(child)

    for entry in shown:
        visit(entry)
    return rows


def points(rows: list[dict]) -> dict:
    """{(backbone, drift_scale, distance): (rate entry, experiment)} from the rows that match the workspace's
    params outside evaluate.guide_pick; the entry with most trials wins, and of equals a named experiment or
    commit before the workspace (whose results are one of theirs or not yet committed)."""
    if not rows or rows[0]["name"] != "workspace":
        raise DataError("dvc exp show --json did not start with the workspace; is this the project's root?")
    base = {k: v for k, v in rows[0]["params"].items() if not k.startswith(SWEPT)}
    out = {}
    for row in rows[1:] + rows[:1]:
        if {k: v for k, v in row["params"].items() if not k.startswith(SWEPT)} != base:
            continue
        for path, m in row["metrics"].items():
            match = METRICS.search(path)
            if not match or "drift_scale" not in m:
                continue
            for distance, shown in m["by_distance"].items():
                # the evaluate stage's own interval: over its training seeds and trials
                entry = {"success_rate": shown["success_rate"], "trials": int(shown["trials"]),
                         "ci95": list(shown["ci95"])}
                key = (match.group(1), float(m["drift_scale"]), float(distance))
                if key not in out or entry["trials"] > out[key][0]["trials"]:
                    out[key] = (entry, row["name"])
    return out


def table_rows(found: dict) -> list[dict]:
    """One row per backbone and drift scale: successes / trials at each distance, the matrix's backbone order."""
    rows = []
    order = {b: i for i, b in enumerate(BACKBONES)}
    for backbone, drift in sorted({k[:2] for k in found}, key=lambda k: (order.get(k[0], len(order)), k[1])):
        row, names = {"backbone": backbone, "drift_scale": drift}, set()
        for (b, d, distance), (entry, name) in sorted(found.items()):
            if (b, d) == (backbone, drift):
                wins = round(entry["success_rate"] * entry["trials"])
                row |= {f"{distance} m": f"{wins}/{entry['trials']}", f"{distance} m rate": entry["success_rate"],
                        f"{distance} m low": entry["ci95"][0], f"{distance} m high": entry["ci95"][1]}
                names.add(name)
        rows.append(row | {"experiments": ", ".join(sorted(names))})
    return rows


def figure(found: dict, path: Path) -> None:
    """Success against drift scale, one panel per initial distance, a line per backbone (95 % bars over training seeds and trials)."""
    distances = sorted({k[2] for k in found})
    backbones = sorted({k[0] for k in found}, key=lambda b: BACKBONES.index(b) if b in BACKBONES else len(BACKBONES))
    fig, axes = plt.subplots(1, len(distances), figsize=(3.2 * len(distances), 3.4), sharey=True, squeeze=False)
    for ax, distance in zip(axes[0], distances):
        for backbone in backbones:
            at = sorted((k[1], e) for k, (e, _) in found.items() if k[0] == backbone and k[2] == distance)
            if not at:
                continue
            xs = [d for d, _ in at]
            ys = [100 * e["success_rate"] for _, e in at]
            # clipped at 0: at 0 % or 100 % a bound equals the rate up to rounding
            err = [[max(0.0, 100 * (e["success_rate"] - e["ci95"][0])) for _, e in at],
                   [max(0.0, 100 * (e["ci95"][1] - e["success_rate"])) for _, e in at]]
            ax.errorbar(xs, ys, yerr=err, marker="o", capsize=3, label=backbone)
        ax.set_title(f"from {distance} m")
        ax.set_xlabel("drift scale (x guide_pick.drift)")
        ax.set_ylim(0, 105)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("guide-and-pick success (%)")
    axes[0][-1].legend(fontsize=7, loc="lower left")
    fig.suptitle("guide_pick: success against wheel drift (DVC experiments; 95 % intervals over training seeds and trials)")
    save_figure(fig, path)


def markdown(rows: list[dict], distances: list[float], drift: dict) -> str:
    lines = ["# guide_pick sweeps: wheel drift and 2.0 m", "",
             "Generated by `python -m tools.sweeps table` from `dvc exp show --json`: each point is an evaluate "
             "stage of a DVC experiment (named in the last column) that changed only `evaluate.guide_pick` "
             "against the workspace. The drift scale multiplies the wheel drift of `guide_pick.drift` "
             f"(length sd {drift['length']:g}, heading sd {drift['heading_deg']:g} deg, yaw sd "
             f"{drift['yaw_deg']:g} deg at 1.0) in the trials only; the heads were trained on demonstrations "
             "at scale 1.0. Successes / trials over every training seed's heads, then the rate with its 95 % "
             "interval over training seeds and trials.", "",
             "![success against drift](drift.png)", "",
             "| backbone | drift scale | " + " | ".join(f"{d} m" for d in distances) + " | experiments |",
             "|---|---|" + "---|" * len(distances) + "---|"]
    for row in rows:
        cells = [cell({"success_rate": row[f"{d} m rate"], "trials": int(row[f"{d} m"].split("/")[1]),
                       "ci95": (row[f"{d} m low"], row[f"{d} m high"])}, 1) if f"{d} m" in row else "-"
                 for d in distances]
        lines.append(f"| {row['backbone']} | {row['drift_scale']:g} | " + " | ".join(cells) + f" | {row['experiments']} |")
    return "\n".join(lines) + "\n"


def command(*args: str) -> str:
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{' '.join(args)} failed:\n{done.stdout}{done.stderr}")
    return done.stdout


def dvc(*args: str) -> str:
    return command("dvc", *args)


def table(out: Path = OUT, commits: int = 1) -> list[dict]:
    """reports/sweeps/ from the experiments dvc shows of the last `commits` commits (their params are checked,
    their code is not: count older commits only when they did not change the pipeline); returns the rows."""
    rows = experiments(json.loads(dvc("exp", "show", "--json", "--no-pager", "-n", str(commits))))
    found = points(rows)
    if not found:
        raise DataError("no guide_pick evaluate metrics with a drift_scale in the experiments; run "
                        "`make repro` first, then `make sweeps`")
    distances = sorted({k[2] for k in found})
    drift = {k.split(".")[-1]: v for k, v in rows[0]["params"].items() if k.startswith("guide_pick.drift.")}
    listed = table_rows(found)
    figure(found, out / "drift.png")
    store.write_csv(out / "sweeps.csv", listed)
    store.atomic_write_bytes(out / "README.md", markdown(listed, distances, drift).encode())
    return listed


def queue_commands(drifts, pairs, distances, sets=()) -> list[list[str]]:
    """The `dvc exp run --queue` command line of each drift scale's experiment."""
    for pair in pairs:
        if not pair.startswith("guide_pick-") or pair.removeprefix("guide_pick-") not in BACKBONES:
            raise ParamsError(f"sweep pair {pair!r}: valid pairs are guide_pick-<backbone>, backbones: "
                              f"{', '.join(BACKBONES)}")
    listed = "[" + ",".join(repr(float(d)) for d in distances) + "]"
    return [["dvc", "exp", "run", "--queue", "-n", f"drift-{float(s):g}", *[a for kv in sets for a in ("-S", kv)],
             "-S", f"{SWEPT}drift_scale={float(s)!r}", "-S", f"{SWEPT}distances={listed}",
             *[f"evaluate@{pair}" for pair in pairs]] for s in drifts]


def queue_and_wait(commands: list[list[str]], label: str, poll_seconds: float = 10.0) -> None:
    """Queue each `dvc exp run --queue -n <name> ...` command whose experiment is not there yet, run the queue one
    experiment at a time (one stage already takes both cores) and wait for it; stop if any of them failed."""
    have = set(dvc("exp", "list", "--name-only").split())
    for command in commands:
        if command[5] in have:
            print(f"{label}: {command[5]} already exists; kept (dvc exp remove {command[5]} to rerun it)")
            continue
        dvc(*command[1:])
    dvc("queue", "start", "-j", "1")
    while re.search(r"\b(Queued|Running)\b", status := dvc("queue", "status")):
        time.sleep(poll_seconds)
    names = {command[5] for command in commands}
    failed = [line for line in status.splitlines() if line.split()[1:2] and line.split()[1] in names
              and "Failed" in line]
    if failed:
        raise RuntimeError(f"{label} experiments failed (`dvc queue logs <name>` shows why):\n" + "\n".join(failed))


def run(drifts, pairs, distances, sets=()) -> list[dict]:
    """Queue the sweep's experiments (those not already there), run them one at a time, write the table."""
    queue_and_wait(queue_commands(drifts, pairs, distances, sets), "sweeps")
    return table()


def cli(argv, prog: str, options, run, table, wrote: str) -> None:
    """The command line of an experiment tool: `run` (queue, run, then the table) or `table`, with -S overrides
    and --commits beside the tool's own `options(parser)`; `run(args)` and `table(commits)` return its rows."""
    parser = argparse.ArgumentParser(prog=prog, description=sys.modules[run.__module__].__doc__.split("\n")[0])
    parser.add_argument("action", choices=("run", "table"))
    options(parser)
    parser.add_argument("--set", dest="sets", action="append", default=[], help="another -S override")
    parser.add_argument("--commits", type=int, default=1, help="table: also count the experiments of the last N "
                        "commits (only where those commits did not change the pipeline's code)")
    args = parser.parse_args(argv)
    try:
        rows = run(args) if args.action == "run" else table(commits=args.commits)
    except (ParamsError, DataError, RuntimeError) as error:
        sys.exit(f"error: {error}")
    print(f"{prog.split('.')[-1]}: wrote {wrote} for {len(rows)} rows")


def _options(parser) -> None:
    parser.add_argument("--drifts", type=float, nargs="+", default=DRIFTS)
    parser.add_argument("--pairs", nargs="+", default=PAIRS)
    parser.add_argument("--distances", type=float, nargs="+", default=DISTANCES)


def main(argv=None) -> None:
    cli(argv, "python -m tools.sweeps", _options, lambda a: run(a.drifts, a.pairs, a.distances, a.sets), table,
        f"{OUT}/README.md")


if __name__ == "__main__":
    main()
