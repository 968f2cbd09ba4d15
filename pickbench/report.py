"""reports/README.md, its figures and tables: generated from the metrics files alone, the papers' numbers beside.

Every number of ours in the report is read from reports/metrics/; the papers' numbers are the constants below,
labelled as the papers' real-robot results.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pickbench import store  # noqa: E402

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
GUIDE_PICK_BACKBONES = ("resnet50", "vgg16", "vgg19")
HEAD_NAMES = {"projection": "projection (floor grid through the calibrated cameras, then IK)",
              "paper": "paper (FC + sigmoid joint angles, eq. 1)"}


def _pct(value: float, decimals: int) -> str:
    return f"{100 * value:.{decimals}f} %"


def _cell(entry: dict, decimals: int) -> str:
    wins = round(entry["success_rate"] * entry["trials"])
    low, high = entry["ci95"]
    return f"{wins}/{entry['trials']} = {_pct(entry['success_rate'], decimals)} [{100 * low:.0f}-{100 * high:.0f}]"


def load_metrics(root: Path, task: str, backbones) -> dict:
    m = root / "reports" / "metrics"
    out = {"demos": store.read_json(m / "demos" / f"{task}.json", "demos metrics")}
    for stage in ("features", "train", "evaluate"):
        out[stage] = {b: store.read_json(m / stage / f"{task}-{b}.json", f"{stage} metrics") for b in backbones}
    return out


def success_figure(metrics: dict, path: Path) -> None:
    """Success by initial distance per backbone, with Wilson 95 % bars, beside the paper's real robot."""
    groups = [(f"{b} ({metrics['features'][b]['weights']})", metrics["evaluate"][b]["by_distance"])
              for b in metrics["evaluate"]]
    distances = list(groups[0][1])
    paper = {d: {"success_rate": w / n} for d, (w, n) in PAPER_GUIDE_PICK["by_distance"].items()}
    fig, ax = plt.subplots(figsize=(7.5, 4))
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
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("guide_pick: closed-loop success by initial distance (95 % Wilson intervals)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def guide_pick_section(metrics: dict, decimals: int) -> tuple[list[str], list[dict]]:
    demos, feats, train, ev = metrics["demos"], metrics["features"], metrics["train"], metrics["evaluate"]
    primary = next(iter(ev.values()))["pick_head"]
    lines = ["## guide_pick: visually guided picking with an omnidirectional mobile manipulator", ""]
    lines += [f"Closed loop, {next(iter(ev.values()))['trials']} trials per backbone with fresh seeds; the policy sees "
              f"only the stereo pair; success only when physics says the object was lifted and held. Picking head: "
              f"{HEAD_NAMES[primary]}. Brackets: 95 % Wilson interval.", ""]
    ranked = sorted(ev, key=lambda b: -ev[b]["success_rate"])
    distances = list(ev[ranked[0]]["by_distance"])
    lines += ["| backbone | weights | " + " | ".join(f"{d} m" for d in distances) + " | total |",
              "|---|---|" + "---|" * (len(distances) + 1)]
    rows = []
    for b in ranked:
        by = ev[b]["by_distance"]
        lines.append(f"| {b} | {feats[b]['weights']} | " + " | ".join(_cell(by[d], decimals) for d in by)
                     + f" | {_cell(ev[b], decimals)} |")
        rows += [{"backbone": b, "weights": feats[b]["weights"], "distance": d, **{k: by[d][k] for k in
                  ("success_rate", "trials")}, "ci_low": by[d]["ci95"][0], "ci_high": by[d]["ci95"][1]} for d in by]
    p = PAPER_GUIDE_PICK
    paper_cells = " | ".join(f"{p['by_distance'][d][0]}/{p['by_distance'][d][1]} = "
                             f"{_pct(p['by_distance'][d][0] / p['by_distance'][d][1], decimals)}"
                             if d in p["by_distance"] else "" for d in distances)
    lines.append(f"| *paper 1, real robot* | ImageNet VGG19 | {paper_cells} | "
                 f"{p['total'][0]}/{p['total'][1]} = {_pct(p['total'][0] / p['total'][1], decimals)} |")
    lines += ["", f"![success by distance](figures/guide_pick_success_by_distance.png)", ""]

    lines += ["### Both picking heads on the same trials", "",
              "At every stop pose each head's grasp is executed from the same saved physics state (restored "
              "before each head).", "",
              "| backbone | " + " | ".join(HEAD_NAMES) + " |", "|---|" + "---|" * len(HEAD_NAMES)]
    for b in ranked:
        lines.append(f"| {b} | " + " | ".join(_cell(ev[b]["by_pick_head"][h], decimals) for h in HEAD_NAMES) + " |")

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
            lines.append(f"| {b} | " + " | ".join(_cell(by[o], decimals) if o in by else "" for o in objects) + " |")

    lines += ["", "### Offline: held-out episodes", "",
              "| backbone | guiding accuracy | joint error, paper head (deg) | joint error, projection head (deg) | "
              "grasp position error paper / projection (cm, median) | pick MSE (eq. 1) | s / epoch | "
              "paper 1 Table 1: MSE, s / epoch |", "|---|---|---|---|---|---|---|---|"]
    for b in ranked:
        t = train[b]
        ph = t["by_pick_head"]
        ref = p["table1"][b]
        lines.append(f"| {b} | {_pct(t['guide_accuracy'], decimals)} | {ph['paper']['joint_mae_deg']:.2f} | "
                     f"{ph['projection']['joint_mae_deg']:.2f} | {ph['paper']['position_error_cm_median']:.1f} / "
                     f"{ph['projection']['position_error_cm_median']:.1f} | {t['pick_mse']:.2e} | "
                     f"{t['epoch_seconds']:.2f} | {ref['test_mse']:.0e}, {ref['epoch_s']} |")
    lines.append(f"| *paper 1, real robot* | {_pct(p['guide_accuracy'], decimals)} | {p['pick_error_deg']} | | | | | |")

    lines += ["", "### Data and features", "",
              f"Demonstrations: {demos['episodes']} expert episodes, {demos['samples']} stereo samples "
              f"({demos['pick_samples']} stop poses); the scripted expert picked {_pct(demos['expert_success_rate'], decimals)}.",
              "", "| backbone | weights | layer | feature map (stereo) | precision | images / s |", "|---|---|---|---|---|---|"]
    for b in ranked:
        f = feats[b]
        lines.append(f"| {b} | {f['weights']} | {f['layer']} | {' x '.join(map(str, f['feature_shape']))} | "
                     f"{f['precision']}{' compiled' if f['compiled'] else ''} | {f['images_per_second']:.1f} |")
    best = ranked[0]
    overlap = [f"{a} and {b}" for a, b in zip(ranked, ranked[1:]) if ev[b]["ci95"][1] >= ev[a]["ci95"][0]]
    lines += ["", f"Ranking here: {' > '.join(ranked)} (closed-loop total"
              + (f"; the 95 % intervals of {', '.join(overlap)} overlap, so their order is not established by "
                 f"these trials" if overlap else "") + "). The paper found VGG19 best of the three on "
              f"its real robot with ImageNet weights; "
              + ("the ranking matches." if best == "vgg19" else f"here {best} leads.")
              + (" These trunks had random weights (no ImageNet file in TORCH_HOME), so the ranking says how well"
                 " each architecture's random features carry position, not what ImageNet pretraining adds."
                 if any(feats[b]["weights"] == "random" for b in ranked) else ""), ""]
    return lines, rows


def write(root: Path, settings, profile: str) -> None:
    root = Path(root)
    metrics = load_metrics(root, "guide_pick", GUIDE_PICK_BACKBONES)
    lines = ["# pickbench results", "",
             f"Generated by `dvc repro` (stage `report`) from `reports/metrics/` on the `{profile}` profile. "
             "The papers' numbers are their real-robot results, shown for reference.", ""]
    section, rows = guide_pick_section(metrics, settings.decimals)
    lines += section
    success_figure(metrics, root / "reports" / "figures" / "guide_pick_success_by_distance.png")
    store.write_csv(root / "reports" / "plots" / "report" / "guide_pick_success_by_distance.csv", rows)
    store.atomic_write_bytes(root / "reports" / "README.md", ("\n".join(lines) + "\n").encode())
