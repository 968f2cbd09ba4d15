"""guide_pick's section of reports/README.md: success by distance beside paper 1's real robot, the heads' test
metrics, the guiding confusion; paper 1's numbers are the constants below."""
from __future__ import annotations

from pathlib import Path

from pickbench.results.tables import (INTERVAL, cell, features_table, percent, plt, ranked_by_success, save_figure,
                                      seed_cell, seeds_text)

# Paper 1 (guide_pick), real robot: Table 2 (trials by initial distance), Table 1 (backbones), text.
PAPER_GUIDE_PICK = {
    "by_distance": {"0.5": (13, 15), "1.0": (12, 15), "1.5": (18, 25)},
    "total": (43, 55),
    "guide_accuracy": 0.865,
    "pick_error_deg": 2.875,
    "table1": {"resnet50": {"memory_mb": 99, "epoch_s": 80, "test_mse": 20e-4},
               "vgg16": {"memory_mb": 528, "epoch_s": 32, "test_mse": 13e-4},
               "vgg19": {"memory_mb": 549, "epoch_s": 32, "test_mse": 4e-4}},
}
# Paper 1's ranking by Table 1's test MSE (lower is better).
PAPER_GUIDE_PICK_RANKING = sorted(PAPER_GUIDE_PICK["table1"], key=lambda b: PAPER_GUIDE_PICK["table1"][b]["test_mse"])
HEAD_NAMES = {"projection": "projection (floor grid through the calibrated cameras, then IK)",
              "paper": "paper (FC + sigmoid joint angles, eq. 1)"}


def success_figure(metrics: dict, path: Path) -> None:
    """Success by initial distance per backbone, with bars of the interval over training seeds and trials, beside
    the paper's real robot."""
    groups = [(f"{b} ({metrics['features'][b]['weights']})", metrics["evaluate"][b]["by_distance"])
              for b in metrics["evaluate"]]
    distances = list(groups[0][1])
    paper = {d: {"success_rate": w / n} for d, (w, n) in PAPER_GUIDE_PICK["by_distance"].items()}
    fig, ax = plt.subplots(figsize=(10, 4.2))
    width = 0.8 / (len(groups) + 1)
    for k, (label, by) in enumerate(groups):
        xs = [i + (k - len(groups) / 2) * width for i in range(len(distances))]
        rates = [100 * by[d]["success_rate"] for d in distances]
        errors = [[100 * (by[d]["success_rate"] - by[d]["ci95"][0]) for d in distances],
                  [100 * (by[d]["ci95"][1] - by[d]["success_rate"]) for d in distances]]
        ax.bar(xs, rates, width, yerr=errors, capsize=3, label=label)
    xs = [i + (len(groups) / 2) * width for i in range(len(distances))]
    ax.bar(xs, [100 * paper[d]["success_rate"] if d in paper else 0.0 for d in distances], width,
           color="lightgrey", hatch="//", label="paper 1, real robot (VGG19)")
    ax.set_xticks(range(len(distances)), [f"{d} m" for d in distances])
    ax.set_ylabel("guide-and-pick success (%)")
    ax.set_ylim(0, 105)
    ax.set_xlabel("initial distance")
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    ax.set_title(f"guide_pick: closed-loop success by initial distance ({INTERVAL})", fontsize=10)
    save_figure(fig, path)


def guide_pick_section(metrics: dict, decimals: int) -> tuple[list[str], list[dict]]:
    demos, feats, train, ev = metrics["demos"], metrics["features"], metrics["train"], metrics["evaluate"]
    first = next(iter(ev.values()))
    primary, seeds = first["pick_head"], len(first["by_seed"])
    lines = ["## guide_pick: visually guided picking with an omnidirectional mobile manipulator", ""]
    lines += [f"Closed loop: each backbone's heads trained with {seeds} training seeds, each seed's heads on "
              f"{first['by_seed'][0]['trials']} fresh trials of its own (trial i of a seed the same scene for every "
              f"backbone), {first['trials']} trials per backbone in all; the policy sees only the stereo pair; "
              f"success only when physics says the object was lifted and held. Picking head: "
              f"{HEAD_NAMES[primary]}. Success is pooled over the seeds' trials; brackets: {INTERVAL}; per seed: "
              f"each training seed's success.", ""]
    ranked = ranked_by_success(ev)
    distances = list(ev[ranked[0]]["by_distance"])
    lines += ["| backbone | weights | " + " | ".join(f"{d} m" for d in distances)
              + f" | total | per seed ({seeds_text(first)}) |", "|---|---|" + "---|" * (len(distances) + 2)]
    rows = []
    for b in ranked:
        by = ev[b]["by_distance"]
        lines.append(f"| {b} | {feats[b]['weights']} | " + " | ".join(cell(by[d], decimals) for d in by)
                     + f" | {cell(ev[b], decimals)} | {seed_cell(ev[b])} |")
        rows += [{"backbone": b, "weights": feats[b]["weights"], "distance": d, **{k: by[d][k] for k in
                  ("success_rate", "trials")}, "ci_low": by[d]["ci95"][0], "ci_high": by[d]["ci95"][1]} for d in by]
    p = PAPER_GUIDE_PICK
    paper_cells = " | ".join(f"{p['by_distance'][d][0]}/{p['by_distance'][d][1]} = "
                             f"{percent(p['by_distance'][d][0] / p['by_distance'][d][1], decimals)}"
                             if d in p["by_distance"] else "" for d in distances)
    lines.append(f"| *paper 1, real robot* | ImageNet VGG19 | {paper_cells} | "
                 f"{p['total'][0]}/{p['total'][1]} = {percent(p['total'][0] / p['total'][1], decimals)} | |")
    lines += ["", "![success by distance](figures/guide_pick_success_by_distance.png)", ""]

    lines += ["### Both picking heads on the same trials", "",
              "Each head grasps at the same stop pose: for every head after the first the trial is rebuilt (its "
              "draws and the policy's motions driven again, checked to reach the stop pose bit for bit), never "
              "restored from a saved state.", "",
              "| backbone | " + " | ".join(HEAD_NAMES) + " |", "|---|" + "---|" * len(HEAD_NAMES)]
    for b in ranked:
        lines.append(f"| {b} | " + " | ".join(cell(ev[b]["by_pick_head"][h], decimals) for h in HEAD_NAMES) + " |")

    lines += ["", "### Why trials failed", "", "| backbone | " + " | ".join(f"{h} head" for h in HEAD_NAMES) + " |",
              "|---|" + "---|" * len(HEAD_NAMES)]
    for b in ranked:
        cells = []
        for h in HEAD_NAMES:
            failures = ev[b]["by_pick_head"][h]["failures"]
            cells.append(", ".join(f"{k} {v}" for k, v in failures.items()) or "none")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")

    objects = sorted({o for b in ranked for o in ev[b].get("by_object", {})})
    if objects:
        lines += ["", f"### Success by object ({primary} head)", "",
                  "| backbone | " + " | ".join(objects) + " |", "|---|" + "---|" * len(objects)]
        for b in ranked:
            by = ev[b]["by_object"]
            lines.append(f"| {b} | " + " | ".join(cell(by[o], decimals) if o in by else "" for o in objects) + " |")

    lines += ["", "### Offline: held-out episodes", "",
              f"Each number is the mean over the {len(train[ranked[0]]['seeds'])} training seeds' heads, each on "
              "the held-out episodes.", "",
              "| backbone | guiding accuracy | joint error, paper head (deg) | joint error, projection head (deg) | "
              "grasp position error paper / projection (cm, median) | pick MSE (eq. 1) | s / epoch | "
              "paper 1 Table 1: MSE, s / epoch |", "|---|---|---|---|---|---|---|---|"]
    for b in ranked:
        t = train[b]
        ph = t["by_pick_head"]
        ref = p["table1"].get(b)
        lines.append(f"| {b} | {percent(t['guide_accuracy'], decimals)} | {ph['paper']['joint_mae_deg']:.2f} | "
                     f"{ph['projection']['joint_mae_deg']:.2f} | {ph['paper']['position_error_cm_median']:.1f} / "
                     f"{ph['projection']['position_error_cm_median']:.1f} | {t['pick_mse']:.2e} | "
                     f"{t['epoch_seconds']:.2f} | "
                     + (f"{ref['test_mse']:.1e}, {ref['epoch_s']}" if ref else "not tested") + " |")
    lines.append(f"| *paper 1, real robot* | {percent(p['guide_accuracy'], decimals)} | {p['pick_error_deg']} "
                 "| | | | | |")

    lines += ["", "### Data and features", "",
              f"Demonstrations: {demos['episodes']} expert episodes, {demos['samples']} stereo samples "
              f"({demos['pick_samples']} stop poses); the scripted expert picked "
              f"{percent(demos['expert_success_rate'], decimals)}.",
              ""] + features_table(feats, ranked, "stereo")
    return lines, rows


def confusion_figure(train: dict, backbone: str, path: Path) -> None:
    """The guiding head's confusion matrix on held-out episodes (rows: expert, columns: predicted), the mean of
    the training seeds' counts; shaded by each row's share."""
    confusion = train["guide_confusion"]
    labels, matrix = confusion["labels"], confusion["matrix"]
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    ax.imshow([[v / max(1, sum(row)) for v in row] for row in matrix], cmap="Blues", vmin=0, vmax=1)
    for i, row in enumerate(matrix):
        for j, v in enumerate(row):
            ax.text(j, i, f"{v:.0f}" if v == round(v) else f"{v:.1f}", ha="center", va="center", fontsize=8,
                    color="white" if v > 0.6 * max(1, sum(row)) else "black")
    ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("expert")
    ax.set_title(f"guide_pick guiding, held-out episodes: {backbone}\n(mean counts over {len(train['seeds'])} "
                 f"training seeds)", fontsize=10)
    save_figure(fig, path)
