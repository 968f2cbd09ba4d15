"""reports/README.md, its figures and tables: generated from the stages' outputs, the papers' numbers beside.

Every number of ours in the report is read from reports/metrics/ and the per-trial rows in reports/plots/ (the
observation strips' images from data/strips/); the papers' numbers are constants of each task's section (guide_pick.py,
cobot_grasp.py beside this file), labelled as the papers' real-robot results. Each pair is trained with several
training seeds: success is pooled over every seed's trials, its intervals and the tests of which gaps are real
hold the variation between training runs (compare.py), and each seed's own success is shown beside.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.ticker
import numpy as np

from pickbench.core import store, strips
from pickbench.core.errors import DataError
from pickbench.core.schema import BACKBONES, CONTROLS
from pickbench.results import compare
from pickbench.results.cobot_grasp import (PAPER_COBOT, PAPER_COBOT_RANKING, SETS_HEADER, cobot_curves_figure,
                                           cobot_scenes, cobot_section, cobot_sets_figure, sets_text, variants_lines)
from pickbench.results.guide_pick import (PAPER_GUIDE_PICK, PAPER_GUIDE_PICK_RANKING, confusion_figure,
                                          guide_pick_section, success_figure)
from pickbench.results.tables import (INTERVAL, cell, load_metrics, order_text, p_text, percent, plt,
                                      ranked_by_success, same_or_each, save_figure, shared_ranks)
from pickbench.tasks import FAMILY


def significance_lines(task: str, ranked: list[str], pairs: list[dict], decimals: int) -> list[str]:
    """The seed-aware paired test of every two backbones as a matrix in rank order: row minus column, Holm-adjusted
    p; and a sentence on what the per-trial McNemar test in the CSV leaves out."""
    by = {(r["a"], r["b"]): r for r in pairs}
    seeds, trials = pairs[0]["seeds"], pairs[0]["trials"]
    lines = [f"### Which gaps are real ({task})", "",
             "Every backbone ran the same trials (trial i of training seed s is the same scene for every backbone), "
             "so each pair is compared trial by trial within each seed, by a two-level paired bootstrap: the "
             "training seeds are resampled, then each chosen seed's trials, the same draws for both backbones, so "
             "that the test's null holds how much success changes from one training run to the next as well as "
             f"from trial to trial. Holm's correction over the {len(pairs)} pairs (family-wise error "
             f"{compare.ALPHA}). {seeds} training seeds, {trials} trials in all: with so few seeds the bootstrap "
             "is approximate and only gaps that hold across the seeds pass. Cell: row's pooled success minus "
             "column's, in points, and the adjusted p; **bold** where the gap is significant. The exact McNemar "
             f"test in `plots/report/{task}_pairwise.csv` (mcnemar_p, mcnemar_p_holm) is per trial only: it "
             "ignores training variation, so it may call a gap real that another training run would not repeat.",
             "", "| | " + " | ".join(ranked[1:]) + " |", "|---|" + "---|" * (len(ranked) - 1)]
    for i, a in enumerate(ranked[:-1]):
        cells = []
        for j, b in enumerate(ranked[1:], start=1):
            if j <= i:
                cells.append("")
                continue
            r = by.get((a, b)) or by[(b, a)]
            diff = 100 * (r["rate_a"] - r["rate_b"]) * (1 if r["a"] == a else -1)
            gap = f"{diff:+.{decimals}f}, {p_text(r['p_holm'])}"
            cells.append(f"**{gap}**" if r["significant"] else gap)
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    significant = [r for r in pairs if r["significant"]]
    if significant:
        named = [f"{r['a']} {'>' if r['rate_a'] > r['rate_b'] else '<'} {r['b']}" for r in significant]
        lines += ["", f"Significant: {', '.join(named)}. Every other gap of the {len(pairs)} is within what "
                  "these training seeds and trials can tell apart."]
    else:
        lines += ["", f"None of the {len(pairs)} gaps is significant: these {seeds} training seeds and their "
                  "trials do not tell the backbones apart."]
    return lines + [""]


def best_lines(task: str, ranked: list[str], pairs: list[dict], rates: dict, decimals: int) -> list[str]:
    """The best backbone by pooled success, and whether the seed-aware test separates it from the second."""
    top = [b for b in ranked if rates[b] == rates[ranked[0]]]
    if len(top) > 1:
        return [f"**Best backbone ({task}).** {', '.join(top[:-1])} and {top[-1]} tie for the highest pooled success "
                f"({percent(rates[top[0]], decimals)}): these trials name no single best backbone.", ""]
    best, second = ranked[0], ranked[1]
    r = next(r for r in pairs if {r["a"], r["b"]} == {best, second})
    text = (f"**Best backbone ({task}).** {best}, at {percent(rates[best], decimals)} pooled success; the second, "
            f"{second}, reached {percent(rates[second], decimals)}. ")
    if r["significant"]:
        text += f"The gap holds across the training seeds (seed-aware test, adjusted {p_text(r['p_holm'])})."
    else:
        text += (f"The seed-aware test does not separate them (adjusted {p_text(r['p_holm'])}): with "
                 f"{r['seeds']} training seeds, {best} leads here but is not shown to be better than {second}.")
    return [text, ""]


def control_lines(task: str, ranked: list[str], pairs: list[dict], rates: dict, decimals: int) -> list[str]:
    """What a CNN adds over the control that has none: which backbones beat the pixels control significantly
    (the seed-aware test)."""
    lines = []
    for control in (c for c in CONTROLS if c in ranked):
        above, below = [], []
        for r in pairs:
            if r["significant"] and control in (r["a"], r["b"]):
                other = r["b"] if r["a"] == control else r["a"]
                (above if rates[other] > rates[control] else below).append(other)
        same = [b for b in ranked if b != control and b not in above + below]
        text = (f"**What a CNN adds ({task}).** The {control} control, the same heads on the downsampled images "
                f"with no CNN, reached {percent(rates[control], decimals)} (rank {shared_ranks(rates)[control]} of "
                f"{len(ranked)}). By the seed-aware test: ")
        text += f"significantly above it: {', '.join(above)}. " if above else "no backbone is significantly above it. "
        if below:
            text += f"Significantly below it: {', '.join(below)}. "
        if same:
            text += f"Not distinguishable from it across these training seeds: {', '.join(same)}."
        lines += [text.strip(), ""]
    return lines


def ranking_lines(ranked: list[str], rates: dict[str, float], pairs: list[dict], paper_ranking: list[str],
                  paper: str, random_weights: bool) -> list[str]:
    """Our ranking beside the paper's, in a plain sentence on what differs ('=' where success ties), and which of
    the paper's pairs the seed-aware test separates here."""
    ours = [b for b in ranked if b in paper_ranking]
    text = (f"Ranking here (the {', '.join(CONTROLS)} control included): {order_text(ranked, rates)}. Of the "
            f"backbones the paper compared, ours rank {order_text(ours, rates)}; {paper} ranked them "
            f"{' > '.join(paper_ranking)}: ")
    # Reversed: a pair the paper orders one way and our success strictly the other way (a tie reverses nothing).
    reversed_pairs = [(a, b) for i, a in enumerate(paper_ranking) for b in paper_ranking[i + 1:] if rates[b] > rates[a]]
    if ours == paper_ranking:
        text += "the same order."
    elif not reversed_pairs:
        text += "the same order, but for ties."
    else:
        best = [b for b in ours if rates[b] == rates[ours[0]]]
        text += (f"the order differs. The paper's best, {paper_ranking[0]}, is rank "
                 f"{shared_ranks(rates)[paper_ranking[0]]} of {len(ranked)} here; our best of its set is "
                 f"{' and '.join(best)}{' (tied)' if len(best) > 1 else ''}.")
    significant = {frozenset((r["a"], r["b"])) for r in pairs if r["significant"]}
    separated = [(a, b) if rates[a] > rates[b] else (b, a) for i, a in enumerate(paper_ranking)
                 for b in paper_ranking[i + 1:] if frozenset((a, b)) in significant]  # (better, worse) here
    text += (f" The seed-aware test separates {len(separated)} of the "
             f"{len(paper_ranking) * (len(paper_ranking) - 1) // 2} pairs of the paper's backbones here"
             + "".join(f"{': ' if k == 0 else ', '}{a} > {b}" for k, (a, b) in enumerate(separated)))
    if reversed_pairs:
        against = sum((b, a) in separated for a, b in reversed_pairs)
        text += (f"; of the {len(reversed_pairs)} ordered against the paper's order, "
                 + (f"{against} {'holds' if against == 1 else 'hold'} across the training seeds." if against else
                    "none holds across the training seeds, so these runs do not contradict the paper's order."))
    else:
        text += "."
    if random_weights:
        text += (" Some of these trunks had random weights (no ImageNet file in TORCH_HOME, or `weights: random`: "
                 "see the weights column), so for them the ranking says how well each architecture's random "
                 "features carry position, not what ImageNet pretraining adds.")
    return [text, ""]


def cost_figure(tasks: dict[str, dict], path: Path) -> None:
    """Success against the trunk's speed (images/s of feature extraction), one panel per task."""
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 4), sharey=True)
    for ax, (task, metrics) in zip(axes, tasks.items()):
        for b, e in metrics["evaluate"].items():
            speed = metrics["features"][b]["images_per_second"]
            low, high = e["ci95"]
            ax.errorbar([speed], [100 * e["success_rate"]], yerr=[[100 * (e["success_rate"] - low)],
                        [100 * (high - e["success_rate"])]], fmt="o", capsize=3)
            ax.annotate(b, (speed, 100 * e["success_rate"]), textcoords="offset points", xytext=(5, 4), fontsize=8)
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("feature extraction, images / s (log scale)")
        ax.set_title(task)
    axes[0].set_ylabel(f"success (%)\nbars: {INTERVAL}", fontsize=9)
    fig.suptitle("Success against feature cost: each features stage's rate where it ran (precision as in the tables)")
    save_figure(fig, path)


def seeds_figure(tasks: dict[str, dict], path: Path) -> list[dict]:
    """Each training seed's success (small points) and the pooled rate with its interval, one panel per task,
    backbones in the task's rank order; returns the plotted rows (one per task, backbone and seed)."""
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 4.2), sharey=True)
    rows = []
    for ax, (task, metrics) in zip(axes, tasks.items()):
        ev = metrics["evaluate"]
        ranked = ranked_by_success(ev)
        ranks = shared_ranks({b: ev[b]["success_rate"] for b in ranked})
        seeds = [s["seed"] for s in ev[ranked[0]]["by_seed"]]
        for x, b in enumerate(ranked):
            e = ev[b]
            low, high = e["ci95"]
            ax.bar([x], [100 * e["success_rate"]], 0.7, yerr=[[100 * (e["success_rate"] - low)],
                   [100 * (high - e["success_rate"])]], capsize=3, color="lightgrey", edgecolor="grey",
                   label="pooled" if x == 0 else None)
            for k, s in enumerate(e["by_seed"]):
                ax.scatter([x + 0.15 * (k - (len(seeds) - 1) / 2)], [100 * s["success_rate"]], s=16,
                           color=f"C{k}", label=f"training seed {s['seed']}" if x == 0 else None, zorder=3)
                rows.append({"task": task, "backbone": b, "rank": ranks[b], "seed": s["seed"],
                             "success_rate": s["success_rate"], "trials": s["trials"],
                             "pooled_success_rate": e["success_rate"], "pooled_ci_low": low, "pooled_ci_high": high})
        ax.set_xticks(range(len(ranked)), ranked, rotation=45, ha="right", fontsize=8)
        ax.set_ylim(-3, 118)  # room above 100 % for the legend
        ax.set_yticks(range(0, 101, 20))
        ax.set_title(task)
    axes[0].set_ylabel("success (%)")
    axes[0].legend(loc="upper center", ncol=len(seeds) + 1, fontsize=7)
    fig.suptitle("Success of each training seed's heads (points) beside the pooled rate (bars, "
                 f"{INTERVAL}), backbones in each task's rank order", fontsize=10)
    save_figure(fig, path)
    return rows


def strips_figure(task: str, backbone: str, observed: dict, labels: dict[str, str], path: Path) -> None:
    """What the policy saw in a successful and a failed trial (labels: each kind's training seed and trial):
    both images of each kept frame side by side (left | right, or RGB | depth), the action taken under each, the
    chosen grasp marked on cobot_grasp's RGB."""
    columns = max(len(strip.frames) for strip, _ in observed.values())
    fig, axes = plt.subplots(len(observed), columns, figsize=(max(2.6 * columns + 1, 7.0), 2.2 * len(observed)),
                             squeeze=False)
    for row, (kind, (strip, steps)) in zip(axes, observed.items()):
        for k, ax in enumerate(row):
            ax.axis("off")
            if k >= len(strip.frames):
                continue
            ax.imshow(np.concatenate(list(strip.frames[k]), axis=1))
            if np.isfinite(strip.marks[k]).all():
                ax.plot(*strip.marks[k], marker="+", color="red", markersize=14, markeredgewidth=2)
            label = f"step {steps[k]}: {strip.actions[k]}" if len(strip.frames) > 1 or task == "guide_pick" \
                else strip.actions[k]
            ax.set_title(label, fontsize=7)
        row[0].text(-0.05, 0.5, f"{kind}\n{labels[kind]}\n{strip.outcome}", transform=row[0].transAxes,
                    ha="right", va="center", fontsize=8)
    images = "left | right" if task == "guide_pick" else "RGB | depth"
    fig.suptitle(f"{task}, {backbone}: what the policy saw ({images}), and what it did", fontsize=9)
    save_figure(fig, path)


def comparison_section(tasks: dict[str, dict], decimals: int, random_weights: bool) -> tuple[list[str], list[dict]]:
    """All backbones on every task in one table, ranked by their mean rank over the tasks."""
    ranks = {}
    for task, metrics in tasks.items():
        ev = metrics["evaluate"]
        # ties share the better rank
        ranks[task] = shared_ranks({b: ev[b]["success_rate"] for b in ev})
    mean_rank = {b: sum(r[b] for r in ranks.values()) / len(ranks) for b in ranks["guide_pick"]}
    order = sorted(mean_rank, key=lambda b: (mean_rank[b], ranks["guide_pick"][b]))
    seeds = len(next(iter(tasks["guide_pick"]["evaluate"].values()))["by_seed"])
    lines = ["## Backbone comparison across the tasks", "",
             f"The same frozen trunks, data, training budget and {seeds} training seeds on every task; each task's "
             "own evaluated head, its success pooled over every seed's trials. cobot_grasp_hard is cobot_grasp "
             "in harder scenes (its section below says how). Rank 1 is the best success within the task; ties "
             "share a rank. Images / s: each features stage's own rate, its images over the time of their trunk "
             "passes (the compilation and the statistics pass before them left out), on whichever machine ran it "
             "(`make bench` times this machine's trunks). Paper columns: the backbones each paper compared (real "
             "robot, ImageNet weights).", "",
             "| backbone | weights | precision | "
             + " | ".join(f"{t} {SETS_HEADER + ' | ' if t != 'guide_pick' else ''}success | rank" for t in tasks)
             + " | mean rank | images / s (" + " / ".join(tasks) + ") | in paper |",
             "|---|---|---|" + "---|" * (sum(3 if t != "guide_pick" else 2 for t in tasks) + 3)]
    rows = []
    for b in order:
        feats = {t: m["features"][b] for t, m in tasks.items()}
        # one value where every task's features agree, else each task's, in the tables' order
        weights, precision = (same_or_each([str(f[key]) for f in feats.values()]) for key in ("weights", "precision"))
        papers = [name for name, tested in (("1", b in PAPER_GUIDE_PICK["table1"]), ("2", b in PAPER_COBOT)) if tested]
        cells, row = [], {"backbone": b, "weights": weights, "precision": precision}
        for t, m in tasks.items():
            e = m["evaluate"][b]
            if t != "guide_pick":
                cells.append(sets_text(e["by_object_set"], decimals))
            cells += [cell(e, decimals), str(ranks[t][b])]
            row |= {f"{t}_success_rate": e["success_rate"], f"{t}_rank": ranks[t][b],
                    f"{t}_images_per_second": feats[t]["images_per_second"]}
        lines.append(f"| {b} | {weights} | {precision} | " + " | ".join(cells)
                     + f" | {mean_rank[b]:.1f} | " + " / ".join(f"{f['images_per_second']:.0f}" for f in feats.values())
                     + f" | {', '.join('paper ' + p for p in papers) or ('control, no CNN' if b in CONTROLS else 'no')}"
                     + " |")
        rows.append(row | {"mean_rank": mean_rank[b]})
    lines += ["", "![success against feature cost](figures/comparison_success_vs_cost.png)", "",
              "How much each backbone's success changes with the training seed: each seed's heads on their own "
              f"trials (points) beside the pooled rate and its {INTERVAL} (bars). Where one backbone's seeds "
              "spread wider than the gaps between backbones, the ranking cannot be read from one training run.", "",
              "![success by training seed](figures/seeds_by_backbone.png)", "",
              "On another machine the demos come out bit for bit the same; the features do not where the trunks "
              "run in bf16 (the precision column), whose rounding differs between CPUs, nor then the heads "
              "trained on them and their trials. A rerun there, or on fresh evaluation seeds, should land within "
              "the intervals, which hold the variation between training seeds as well as between trials.", ""]
    if random_weights:
        lines += ["A trunk with random weights also rests on its draw (`backbones.<name>.trunk_seed`), which the "
                  "training seeds do not vary: `make trunk-seeds` measures that spread on two backbones "
                  "([docs/reproducibility.md](../docs/reproducibility.md#backbone-weights)).", ""]
    return lines, rows


def strips_lines(root: Path, task: str, backbone: str, head: str, figures: Path, draw: bool) -> list[str]:
    """The best backbone's observation strips as a figure (where draw), and the line that shows it. The line is
    read from the per-trial rows: the trials are chosen from them as the evaluate stage chose them (strips.pick,
    by the evaluated head's outcomes, guide_pick's by steps taken), and data/strips must hold those trials."""
    # A strip's trial is its row in the evaluation's order: by training seed, then trial (the table's order).
    spec = compare.TRIALS[FAMILY[task]]
    table, column = compare.trials(root, task, backbone), spec["trial"]
    outcomes = list(table[spec["outcome"](head)])
    picked = strips.pick(outcomes, list(table["steps"]) if FAMILY[task] == "guide_pick" else None)
    labels = {kind: f"seed {table['seed'][i]}, {column} {table[column][i]}" for kind, i in picked.items()}
    name = f"{task}_observations"
    if draw:
        path = root / "data" / "strips" / task / f"{backbone}.npz"
        observed = strips.load(path)
        stored = {kind: (strip.trial, strip.outcome) for kind, (strip, _) in observed.items()}
        if stored != {kind: (i, outcomes[i]) for kind, i in picked.items()}:
            raise DataError(f"{path.relative_to(root)} holds trials {stored}, not the ones the per-trial table "
                            f"picks ({picked}); rerun evaluate@{task}-{backbone}")
        strips_figure(task, backbone, observed, labels, figures / f"{name}.png")
    which = "longest" if task == "guide_pick" else "first"
    shown = " and ".join(f"the {which} {'successful' if kind == 'success' else 'failed'} trial (training "
                         f"{labels[kind]}: {outcomes[i]})" for kind, i in picked.items())
    return [f"What the best backbone's policy ({backbone}, evaluated head) saw and did, in {shown}:", "",
            f"![observations](figures/{name}.png)", ""]


def task_comparison(root: Path, task: str, evaluate: dict, head_key: str, paper_ranking: list[str], paper: str,
                    random_weights: bool, settings, plots: Path) -> tuple[list[str], list[str]]:
    """A task's backbones ranked, every two compared on the same trials of the same training seeds (written to
    <task>_pairwise.csv), and the lines on which gaps are real, the best backbone, what a CNN adds and the ranking
    beside the paper's; (lines, ranked)."""
    ranked = ranked_by_success(evaluate)
    pairs = compare.pairwise(compare.outcomes(root, {b: (task, b, evaluate[b][head_key]) for b in ranked}), task)
    store.write_csv(plots / f"{task}_pairwise.csv", pairs)
    lines = significance_lines(task, ranked, pairs, settings.decimals)
    rates = {b: evaluate[b]["success_rate"] for b in ranked}
    lines += best_lines(task, ranked, pairs, rates, settings.decimals)
    lines += control_lines(task, ranked, pairs, rates, settings.decimals)
    return lines + ranking_lines(ranked, rates, pairs, paper_ranking, paper, random_weights), ranked


def summary(tasks: dict[str, dict]) -> dict:
    """The headline results, reports/metrics/summary.json (the one file dvc.yaml declares as metrics, so that
    `dvc metrics diff` and `dvc exp show` show results, not timings): per task and backbone the pooled success
    rate, its 95 % interval over training seeds and trials and the rate at each initial distance (guide_pick) or on
    each object set (cobot_grasp)."""
    out = {}
    for task, metrics in tasks.items():
        out[task] = {}
        for backbone, e in metrics["evaluate"].items():
            by = "by_distance" if "by_distance" in e else "by_object_set"
            out[task][backbone] = {"success_rate": e["success_rate"], "ci95": e["ci95"],
                                   by: {k: v["success_rate"] for k, v in e[by].items()}}
    return out


def write(root: Path, settings, profile: str, look, physics, draw_strips: bool = True) -> None:
    """The report from the metrics, with the run's cobot_grasp_hard.look and cobot_grasp_physics params, which
    say how the harder scenes look and how long a lifted object must stay held. With draw_strips False the
    observation figures are left as they are: their strips (data/strips) are DVC-cached, not in git, and every
    other output is written from files git holds, so a clean clone can check the committed report."""
    root = Path(root)
    figures, plots = root / "reports" / "figures", root / "reports" / "plots" / "report"
    guide = load_metrics(root, "guide_pick", BACKBONES)
    cobot = load_metrics(root, "cobot_grasp", BACKBONES)
    hard = load_metrics(root, "cobot_grasp_hard", BACKBONES)
    random_weights = any(m["features"][b]["weights"] == "random" for m in (guide, cobot, hard) for b in BACKBONES)

    tasks = {"guide_pick": guide, "cobot_grasp": cobot, "cobot_grasp_hard": hard}
    store.write_json(root / "reports" / "metrics" / "summary.json", summary(tasks))
    overview, rows = comparison_section(tasks, settings.decimals, random_weights)
    cost_figure(tasks, figures / "comparison_success_vs_cost.png")
    store.write_csv(plots / "comparison.csv", rows)
    store.write_csv(plots / "seeds_by_backbone.csv", seeds_figure(tasks, figures / "seeds_by_backbone.png"))

    guide_lines, rows = guide_pick_section(guide, settings.decimals)
    success_figure(guide, figures / "guide_pick_success_by_distance.png")
    store.write_csv(plots / "guide_pick_success_by_distance.csv", rows)
    lines, ranked = task_comparison(root, "guide_pick", guide["evaluate"], "pick_head", PAPER_GUIDE_PICK_RANKING,
                                    "paper 1's Table 1 (test MSE of the picking head)", random_weights, settings, plots)
    confusion_figure(guide["train"][ranked[0]], ranked[0], figures / "guide_pick_confusion.png")
    guide_lines += lines + ["Guiding confusion of the best backbone on held-out episodes (the mean of its training "
                            "seeds' counts):", "",
                            "![guiding confusion](figures/guide_pick_confusion.png)", ""]
    guide_lines += strips_lines(root, "guide_pick", ranked[0], guide["evaluate"][ranked[0]]["pick_head"], figures,
                                draw_strips)

    counts = compare.trials(root, "cobot_grasp", BACKBONES[0])["objects"]
    cobot_lines, scenes = [], cobot_scenes(look, (int(counts.min()), int(counts.max())))
    for task, metrics in (("cobot_grasp", cobot), ("cobot_grasp_hard", hard)):
        lines, rows = cobot_section(task, metrics, scenes[task], physics.moves.lifted_hold, settings.decimals)
        cobot_sets_figure(task, metrics, figures / f"{task}_object_sets.png")
        cobot_curves_figure(root, task, metrics, figures / f"{task}_learning_curves.png")
        store.write_csv(plots / f"{task}_by_object_set.csv", rows)
        if task == "cobot_grasp_hard":
            variant_lines, rows = variants_lines(root, cobot, hard, settings.decimals)
            store.write_csv(plots / "cobot_grasp_variants.csv", rows)
            lines += variant_lines
        compared, ranked = task_comparison(root, task, metrics["evaluate"], "head", PAPER_COBOT_RANKING,
                                           "paper 2's real robot (accuracy over its seen and unseen episodes)",
                                           random_weights, settings, plots)
        cobot_lines += lines + compared + strips_lines(root, task, ranked[0], metrics["evaluate"][ranked[0]]["head"],
                                                       figures, draw_strips)

    lines = ["# pickbench results", "",
             f"Generated by `dvc repro` (stage `report`) from `reports/metrics/` and the per-trial outcomes in "
             f"`reports/plots/evaluate/`, on the `{profile}` profile. The papers' numbers are their real-robot "
             "results, shown for reference.", ""]
    lines += overview + guide_lines + cobot_lines
    store.atomic_write_bytes(root / "reports" / "README.md", ("\n".join(lines) + "\n").encode())
