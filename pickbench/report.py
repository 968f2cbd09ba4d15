"""reports/README.md, its figures and tables: generated from the stages' outputs, the papers' numbers beside.

Every number of ours in the report is read from reports/metrics/ and the per-trial rows in reports/plots/ (the
observation strips from data/strips/); the papers' numbers are the constants below, labelled as the papers'
real-robot results.
"""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import matplotlib.ticker
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pickbench import compare, store, strips  # noqa: E402
from pickbench.config import BACKBONES, CONTROLS  # noqa: E402
from pickbench.errors import DataError  # noqa: E402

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
# Paper 2 (cobot_grasp), real robot: seen (rubber duck, 200 episodes) / unseen (screwdriver, 100) accuracy and
# Table 2's mean seconds per step on a CPU.
PAPER_COBOT = {
    "densenet121": {"seen": 0.700, "unseen": 0.727, "forward_s": 0.408, "backward_s": 0.676},
    "resnext50_32x4d": {"seen": 0.647, "unseen": 0.677, "forward_s": 0.366, "backward_s": 0.760},
    "mobilenet_v2": {"seen": 0.763, "unseen": 0.899, "forward_s": 0.141, "backward_s": 0.217},
    "mnasnet1_0": {"seen": 0.726, "unseen": 0.394, "forward_s": 0.156, "backward_s": 0.257},
}
PAPER_COBOT_EPISODES = {"seen": 200, "unseen": 100}
# Paper 2's ranking by its total accuracy over both objects (weighted by its episodes).
PAPER_COBOT_RANKING = sorted(PAPER_COBOT, key=lambda b: -sum(PAPER_COBOT[b][k] * n for k, n in PAPER_COBOT_EPISODES.items()))
COBOT_HEADS = {
    "projection-rotation": "projection, wrist angles",
    "projection-fixed": "projection, fixed wrist (paper's action)",
    "paper-rotation": "paper's output CNN, wrist angles",
    "paper-fixed": "paper's output CNN, fixed wrist (paper's system)",
}
HEAD_NAMES = {"projection": "projection (floor grid through the calibrated cameras, then IK)",
              "paper": "paper (FC + sigmoid joint angles, eq. 1)"}


def _pct(value: float, decimals: int) -> str:
    return f"{100 * value:.{decimals}f} %"


def _same_or_each(values: list[str]) -> str:
    return values[0] if len(set(values)) == 1 else " / ".join(values)


def cell(entry: dict, decimals: int) -> str:
    wins = round(entry["success_rate"] * entry["trials"])
    low, high = entry["ci95"]
    return f"{wins}/{entry['trials']} = {_pct(entry['success_rate'], decimals)} [{100 * low:.0f}-{100 * high:.0f}]"


def load_metrics(root: Path, task: str, backbones) -> dict:
    m = root / "reports" / "metrics"
    out = {"demos": store.read_json(m / "demos" / f"{task}.json", "demos metrics")}
    for stage in ("features", "train", "evaluate"):
        out[stage] = {b: store.read_json(m / stage / f"{task}-{b}.json", f"{stage} metrics") for b in backbones}
    return out


def ranked_by_success(evaluate: dict) -> list[str]:
    """A task's backbones by success of the evaluated head, best first (ties keep the matrix's order)."""
    return sorted(evaluate, key=lambda b: -evaluate[b]["success_rate"])


def shared_ranks(rates: dict[str, float]) -> dict[str, int]:
    """Rank 1 for the best rate; ties share the better rank (two firsts, then third)."""
    return {b: 1 + sum(rates[o] > rates[b] for o in rates) for b in rates}


def order_text(ranked: list[str], rates: dict[str, float]) -> str:
    """Backbones best first, '>' between different rates and '=' between ties."""
    return ranked[0] + "".join(f" {'=' if rates[b] == rates[a] else '>'} {b}" for a, b in zip(ranked, ranked[1:]))


def save_figure(fig, path: Path) -> None:
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    store.atomic_write_bytes(path, png.getvalue())


def success_figure(metrics: dict, path: Path) -> None:
    """Success by initial distance per backbone, with Wilson 95 % bars, beside the paper's real robot."""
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
    ax.set_title("guide_pick: closed-loop success by initial distance (95 % Wilson intervals)")
    save_figure(fig, path)


def guide_pick_section(metrics: dict, decimals: int) -> tuple[list[str], list[dict]]:
    demos, feats, train, ev = metrics["demos"], metrics["features"], metrics["train"], metrics["evaluate"]
    primary = next(iter(ev.values()))["pick_head"]
    lines = ["## guide_pick: visually guided picking with an omnidirectional mobile manipulator", ""]
    lines += [f"Closed loop, {next(iter(ev.values()))['trials']} trials per backbone with fresh seeds; the policy sees "
              f"only the stereo pair; success only when physics says the object was lifted and held. Picking head: "
              f"{HEAD_NAMES[primary]}. Brackets: 95 % Wilson interval.", ""]
    ranked = ranked_by_success(ev)
    distances = list(ev[ranked[0]]["by_distance"])
    lines += ["| backbone | weights | " + " | ".join(f"{d} m" for d in distances) + " | total |",
              "|---|---|" + "---|" * (len(distances) + 1)]
    rows = []
    for b in ranked:
        by = ev[b]["by_distance"]
        lines.append(f"| {b} | {feats[b]['weights']} | " + " | ".join(cell(by[d], decimals) for d in by)
                     + f" | {cell(ev[b], decimals)} |")
        rows += [{"backbone": b, "weights": feats[b]["weights"], "distance": d, **{k: by[d][k] for k in
                  ("success_rate", "trials")}, "ci_low": by[d]["ci95"][0], "ci_high": by[d]["ci95"][1]} for d in by]
    p = PAPER_GUIDE_PICK
    paper_cells = " | ".join(f"{p['by_distance'][d][0]}/{p['by_distance'][d][1]} = "
                             f"{_pct(p['by_distance'][d][0] / p['by_distance'][d][1], decimals)}"
                             if d in p["by_distance"] else "" for d in distances)
    lines.append(f"| *paper 1, real robot* | ImageNet VGG19 | {paper_cells} | "
                 f"{p['total'][0]}/{p['total'][1]} = {_pct(p['total'][0] / p['total'][1], decimals)} |")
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
              "| backbone | guiding accuracy | joint error, paper head (deg) | joint error, projection head (deg) | "
              "grasp position error paper / projection (cm, median) | pick MSE (eq. 1) | s / epoch | "
              "paper 1 Table 1: MSE, s / epoch |", "|---|---|---|---|---|---|---|---|"]
    for b in ranked:
        t = train[b]
        ph = t["by_pick_head"]
        ref = p["table1"].get(b)
        lines.append(f"| {b} | {_pct(t['guide_accuracy'], decimals)} | {ph['paper']['joint_mae_deg']:.2f} | "
                     f"{ph['projection']['joint_mae_deg']:.2f} | {ph['paper']['position_error_cm_median']:.1f} / "
                     f"{ph['projection']['position_error_cm_median']:.1f} | {t['pick_mse']:.2e} | "
                     f"{t['epoch_seconds']:.2f} | " + (f"{ref['test_mse']:.1e}, {ref['epoch_s']}" if ref else "not tested")
                     + " |")
    lines.append(f"| *paper 1, real robot* | {_pct(p['guide_accuracy'], decimals)} | {p['pick_error_deg']} | | | | | |")

    lines += ["", "### Data and features", "",
              f"Demonstrations: {demos['episodes']} expert episodes, {demos['samples']} stereo samples "
              f"({demos['pick_samples']} stop poses); the scripted expert picked {_pct(demos['expert_success_rate'], decimals)}.",
              ""] + features_table(feats, ranked, "stereo")
    return lines, rows


def features_table(feats: dict, ranked: list[str], maps: str) -> list[str]:
    """The features stage's weights, layer, map shape (of `maps`: what the two slots hold), precision and rate."""
    lines = [f"| backbone | weights | layer | feature map ({maps}) | precision | images / s |", "|---|---|---|---|---|---|"]
    for b in ranked:
        f = feats[b]
        lines.append(f"| {b} | {f['weights']} | {f['layer']} | {' x '.join(map(str, f['feature_shape']))} | "
                     f"{f['precision']}{' compiled' if f['compiled'] else ''} | {f['images_per_second']:.1f} |")
    return lines + [""]


def cobot_sets_figure(task: str, metrics: dict, path: Path) -> None:
    """Seen / unseen success per backbone (primary head) with Wilson bars, beside the paper's real robot."""
    ev = metrics["evaluate"]
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.38
    for k, name in enumerate(("seen", "unseen")):
        xs = [i + (k - 0.5) * width for i in range(len(ev))]
        entries = [ev[b]["by_object_set"][name] for b in ev]
        rates = [100 * e["success_rate"] for e in entries]
        errors = [[100 * (e["success_rate"] - e["ci95"][0]) for e in entries],
                  [100 * (e["ci95"][1] - e["success_rate"]) for e in entries]]
        ax.bar(xs, rates, width, yerr=errors, capsize=3, label=f"{name} objects (ours)")
        tested = [(x, b) for x, b in zip(xs, ev) if b in PAPER_COBOT]
        ax.scatter([x for x, _ in tested], [100 * PAPER_COBOT[b][name] for _, b in tested], marker="_", s=400,
                   color="black", zorder=3, label="paper 2, real robot" if k == 0 else None)
    ax.set_xticks(range(len(ev)), [f"{b}\n({metrics['features'][b]['weights']})" for b in ev], fontsize=8)
    ax.set_ylabel("grasp success (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title(f"{task}: success on seen and unseen objects, head {next(iter(ev.values()))['head']}")
    save_figure(fig, path)


def cobot_curves_figure(root: Path, task: str, metrics: dict, path: Path) -> None:
    """Accuracy over both training sessions (the evaluated head), as paper 2's Figs. 7 and 8."""
    import pandas as pd

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for b, t in metrics["train"].items():
        curve = root / "reports" / "plots" / "train" / f"{task}-{b}" / f"{t['head']}.csv"
        if not curve.exists():
            raise DataError(f"{curve} is missing; rerun train@{task}-{b}")
        table = pd.read_csv(curve)
        for ax, session in zip(axes, (1, 2)):
            part = table[table["session"] == session]
            ax.plot(part["episode"], 100 * part["accuracy"].rolling(5, min_periods=1).mean(), label=b)
    for ax, title in zip(axes, ("session 1: from scratch", "session 2: reward shaping")):
        ax.set_title(title)
        ax.set_xlabel("episode")
    axes[0].set_ylabel("held-out accuracy, eq. 3 (%, mean of 5)")
    axes[1].legend(fontsize=8)
    save_figure(fig, path)


COBOT_TITLES = {
    "cobot_grasp": "deep Q-learning of grasp positions with a fixed cobot and an RGB-D camera",
    "cobot_grasp_hard": "the same task in harder scenes",
}
def _distractors_sentence(demos: dict) -> str:
    """How many distractor boxes the harder scenes' demos had room for (nothing for the plain scenes)."""
    boxes = demos.get("distractors_per_scene")
    if not boxes:
        return ""
    total = sum(boxes.values())
    shares = ", ".join(f"{k} in {100 * v / total:.0f} %" for k, v in sorted(boxes.items(), key=lambda kv: int(kv[0])))
    return f" Distractor boxes per scene: {shares}."


def cobot_scenes(look, objects: tuple[int, int]) -> dict[str, str]:
    """What each cobot variant's scenes hold: objects per scene (fewest, most) as the trials had them, the harder
    variant's look from the cobot_grasp_hard.look params of the run."""
    nuisances = [text for on, text in (
        (look.texture, "on a table patterned with checks, stripes or blotches"),
        (look.lighting, "in a random light (direction, colour, shares, shadows or not)"),
        (look.patches_max > 0, f"beside up to {look.patches_max} flat distractor patches"),
        (look.distractors_max > 0, f"up to {look.distractors_max} solid distractor boxes "
                                   f"({100 * look.distractor_side[0]:g}-{100 * look.distractor_side[1]:g} cm wide, "
                                   f"too wide to grasp, {100 * look.distractor_height[0]:g}-"
                                   f"{100 * look.distractor_height[1]:g} cm tall, clear of the targets)"),
        (look.depth_noise > 0 or look.depth_dropout > 0,
         f"with depth noise ({1000 * look.depth_noise:g} mm sd) and {100 * look.depth_dropout:g} % of depth "
         f"pixels lost")) if on]
    return {"cobot_grasp": f"{objects[0]}-{objects[1]} objects, random table colour",
            "cobot_grasp_hard": "the same objects where cobot_grasp's scene of the same seed has them, "
                                + ", ".join(nuisances or ["with every nuisance turned off"])
                                + "; demos of the same seeds in this look, the same training budget and trial seeds"}


def cobot_section(task: str, metrics: dict, scenes: str, held: float, decimals: int) -> tuple[list[str], list[dict]]:
    demos, feats, train, ev = metrics["demos"], metrics["features"], metrics["train"], metrics["evaluate"]
    first = next(iter(ev.values()))
    primary = first["head"]
    sets = first["by_object_set"]
    lines = [f"## {task}: {COBOT_TITLES[task]}", ""]
    hold = "a second" if held == 1 else f"{held:g} s"
    lines += [f"{sets['seen']['trials']} fresh scenes of seen objects and {sets['unseen']['trials']} of unseen "
              f"objects per backbone ({scenes}); the policy sees only the RGB and depth "
              f"images; every grasp is executed in physics and counts only when an object is lifted and still "
              f"held {hold} later. Evaluated head: {COBOT_HEADS[primary]}. Brackets: 95 % Wilson interval.", ""]
    ranked = ranked_by_success(ev)
    lines += ["| backbone | weights | seen | unseen | total | paper 2, real robot: seen / unseen |",
              "|---|---|---|---|---|---|"]
    rows = []
    for b in ranked:
        by = ev[b]["by_object_set"]
        ref = PAPER_COBOT.get(b)
        lines.append(f"| {b} | {feats[b]['weights']} | {cell(by['seen'], decimals)} | {cell(by['unseen'], decimals)} "
                     f"| {cell(ev[b], decimals)} | "
                     + (f"{_pct(ref['seen'], 1)} / {_pct(ref['unseen'], 1)} (ImageNet)" if ref else "not tested") + " |")
        rows += [{"backbone": b, "weights": feats[b]["weights"], "head": primary, "object_set": name,
                  "success_rate": by[name]["success_rate"], "trials": by[name]["trials"],
                  "ci_low": by[name]["ci95"][0], "ci_high": by[name]["ci95"][1]} for name in by]
    lines += ["", f"![seen and unseen](figures/{task}_seen_unseen.png)", ""]

    heads = list(first["by_head"])
    lines += ["### Every head on the same scenes (seen / unseen)", "",
              "Each scene is rebuilt from its seed for every head's grasp, so every head grasps the same trial. "
              "The paper's action space is a fixed wrist; the rotation variant chooses among "
              "wrist angles as well (one Q-map per angle).", "",
              "| backbone | " + " | ".join(COBOT_HEADS[h] for h in heads) + " |", "|---|" + "---|" * len(heads)]
    for b in ranked:
        cells = []
        for h in heads:
            by = ev[b]["by_head"][h]["by_object_set"]
            cells.append(f"{_pct(by['seen']['success_rate'], decimals)} / {_pct(by['unseen']['success_rate'], decimals)}")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")

    lines += ["", "### Why grasps failed", "", "| backbone | " + " | ".join(COBOT_HEADS[h] for h in heads) + " |",
              "|---|" + "---|" * len(heads)]
    for b in ranked:
        cells = [", ".join(f"{k} {v}" for k, v in ev[b]["by_head"][h]["failures"].items()) or "none" for h in heads]
        lines.append(f"| {b} | " + " | ".join(cells) + " |")

    objects = sorted({o for b in ranked for o in ev[b]["by_object"]})
    lines += ["", f"### Success by object ({primary}; the object nearest the chosen grasp)", "",
              "| backbone | " + " | ".join(objects) + " |", "|---|" + "---|" * len(objects)]
    for b in ranked:
        by = ev[b]["by_object"]
        lines.append(f"| {b} | " + " | ".join(cell(by[o], decimals) if o in by else "" for o in objects) + " |")

    variants = list(next(iter(train.values()))["by_head"])
    lines += ["", "### Training (cached features, eq. 3 from the stored object positions)", "",
              f"Session 1 from scratch, then session 2 with demonstration through reward shaping; "
              f"{next(iter(train.values()))['episodes']} episodes per head in all (paper 2: 1000 and 250). Held-out "
              "hit rate: the greedy action on held-out demo scenes earns eq. 3's reward (no physics). Seconds per "
              "step: the head's on cached features, and the trunk's per RGB-D pair at the features stage's rate; "
              "the paper's include its trunks.", "",
              "| backbone | " + " | ".join(f"{h}: hit rate" for h in variants) + " | final loss | forward / backward s per step "
              f"(head; trunk per RGB-D pair) | training s ({len(variants)} heads) | paper 2 Table 2: forward / backward s |",
              "|---|" + "---|" * (len(variants) + 4)]
    for b in ranked:
        t = train[b]
        trunk = 2.0 / feats[b]["images_per_second"]
        ref = PAPER_COBOT.get(b)
        lines.append(f"| {b} | " + " | ".join(_pct(t["by_head"][h]["train_success_rate"], decimals) for h in variants)
                     + f" | {t['final_loss']:.2e} | {t['forward_seconds']:.4f} / {t['backward_seconds']:.4f}; "
                     f"{trunk:.3f} | {t['seconds']:.0f} | "
                     + (f"{ref['forward_s']:.3f} / {ref['backward_s']:.3f}" if ref else "not tested") + " |")
    lines += ["", f"![learning curves](figures/{task}_learning_curves.png)", ""]

    lines += ["### Data and features", "",
              f"Demonstrations: {demos['episodes']} scenes of the seen objects, each rendered once (RGB and depth) "
              f"and grasped once by an oracle at the true centre of an object, turned across its narrowest width: "
              f"{_pct(demos['expert_success_rate'], decimals)} lifted and held."
              + _distractors_sentence(demos), ""] + features_table(feats, ranked, "RGB + depth")
    return lines, rows


def variants_lines(root: Path, plain: dict, hard: dict, decimals: int) -> tuple[list[str], list[dict]]:
    """Each backbone in both cobot_grasp variants, on trials with the same objects: the change in success and
    whether it is real (exact McNemar, Holm-corrected over the backbones)."""
    ranked = ranked_by_success(hard["evaluate"])
    # Every backbone of both variants on the same scenes (checked), so each backbone's two runs pair up.
    outcomes = compare.outcomes(root, {f"{task}-{b}": (task, b, m["evaluate"][b]["head"])
                                       for task, m in (("cobot_grasp", plain), ("cobot_grasp_hard", hard)) for b in ranked})
    tests = [compare.mcnemar_exact(outcomes[f"cobot_grasp-{b}"], outcomes[f"cobot_grasp_hard-{b}"]) for b in ranked]
    adjusted = compare.holm([t["p"] for t in tests])
    lines = ["### Both variants: what the harder scenes cost each backbone", "",
             "The same trial seeds in both variants, so the same objects in the same places: each backbone's two "
             "runs are compared trial by trial (exact McNemar, Holm's correction over the backbones); **bold** where "
             "the change is significant. Ranked by the harder variant.", "",
             "| backbone | plain: seen / unseen | plain total | hard: seen / unseen | hard total | change, points "
             "(adjusted p) |", "|---|---|---|---|---|---|"]
    rows = []
    for b, test, p_holm in zip(ranked, tests, adjusted):
        e, h = plain["evaluate"][b], hard["evaluate"][b]
        change = 100 * (h["success_rate"] - e["success_rate"])
        shift = f"{change:+.{decimals}f} (" + ("p < 0.001" if p_holm < 0.001 else f"p = {p_holm:.3f}") + ")"
        split = {k: f"{_pct(m['by_object_set']['seen']['success_rate'], decimals)} / "
                    f"{_pct(m['by_object_set']['unseen']['success_rate'], decimals)}" for k, m in (("plain", e), ("hard", h))}
        lines.append(f"| {b} | {split['plain']} | {cell(e, decimals)} | {split['hard']} | {cell(h, decimals)} | "
                     + (f"**{shift}**" if p_holm < compare.ALPHA else shift) + " |")
        rows.append({"backbone": b, "plain_success_rate": e["success_rate"], "hard_success_rate": h["success_rate"],
                     "plain_only": test["a_only"], "hard_only": test["b_only"], "p": test["p"], "p_holm": p_holm,
                     "significant": p_holm < compare.ALPHA})
    return lines + [""], rows


def significance_lines(task: str, ranked: list[str], pairs: list[dict], decimals: int) -> list[str]:
    """The paired test of every two backbones as a matrix in rank order: row minus column, Holm-adjusted p."""
    by = {(r["a"], r["b"]): r for r in pairs}
    lines = [f"### Which gaps are real ({task})", "",
             "Every backbone ran the same trials (the same seeds), so "
             "each pair is compared trial by trial: the exact McNemar test on the trials where exactly one of the two "
             f"succeeded, with Holm's correction over the {len(pairs)} pairs (family-wise error {compare.ALPHA}). "
             "Cell: row's success minus column's, in points, and the adjusted p; **bold** where the gap is "
             "significant.", "",
             "| | " + " | ".join(ranked[1:]) + " |", "|---|" + "---|" * (len(ranked) - 1)]
    for i, a in enumerate(ranked[:-1]):
        cells = []
        for j, b in enumerate(ranked[1:], start=1):
            if j <= i:
                cells.append("")
                continue
            r = by.get((a, b)) or by[(b, a)]
            diff = 100 * (r["rate_a"] - r["rate_b"]) * (1 if r["a"] == a else -1)
            gap = f"{diff:+.{decimals}f}, " + ("p < 0.001" if r["p_holm"] < 0.001 else f"p = {r['p_holm']:.3f}")
            cells.append(f"**{gap}**" if r["significant"] else gap)
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    significant = [r for r in pairs if r["significant"]]
    if significant:
        named = [f"{r['a']} {'>' if r['rate_a'] > r['rate_b'] else '<'} {r['b']}" for r in significant]
        lines += ["", f"Significant: {', '.join(named)}. Every other gap of the {len(pairs)} is within what "
                  "these trials can tell apart."]
    else:
        lines += ["", f"None of the {len(pairs)} gaps is significant: these trials do not tell the backbones apart."]
    return lines + [""]


def control_lines(task: str, ranked: list[str], pairs: list[dict], rates: dict, decimals: int) -> list[str]:
    """What a CNN adds over the control that has none: which backbones beat the pixels control significantly."""
    lines = []
    for control in (c for c in CONTROLS if c in ranked):
        above, below = [], []
        for r in pairs:
            if r["significant"] and control in (r["a"], r["b"]):
                other = r["b"] if r["a"] == control else r["a"]
                (above if rates[other] > rates[control] else below).append(other)
        same = [b for b in ranked if b != control and b not in above + below]
        text = (f"**What a CNN adds ({task}).** The {control} control, the same heads on the downsampled images "
                f"with no CNN, reached {_pct(rates[control], decimals)} (rank {shared_ranks(rates)[control]} of "
                f"{len(ranked)}). ")
        text += (f"Significantly above it: {', '.join(above)}. " if above else "No backbone is significantly above it. ")
        if below:
            text += f"Significantly below it: {', '.join(below)}. "
        if same:
            text += f"Not distinguishable from it on these trials: {', '.join(same)}."
        lines += [text.strip(), ""]
    return lines


def ranking_lines(ranked: list[str], rates: dict[str, float], paper_ranking: list[str], paper: str,
                  random_weights: bool) -> list[str]:
    """Our ranking beside the paper's, in a plain sentence on what differs ('=' where success ties)."""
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
    axes[0].set_ylabel("success (%, 95 % Wilson interval)")
    fig.suptitle("Success against feature cost: each features stage's rate where it ran (precision as in the tables)")
    save_figure(fig, path)


def confusion_figure(train: dict, backbone: str, path: Path) -> None:
    """The guiding head's confusion matrix on held-out episodes (rows: expert, columns: predicted)."""
    confusion = train["guide_confusion"]
    labels, matrix = confusion["labels"], confusion["matrix"]
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    ax.imshow([[v / max(1, sum(row)) for v in row] for row in matrix], cmap="Blues", vmin=0, vmax=1)
    for i, row in enumerate(matrix):
        for j, v in enumerate(row):
            ax.text(j, i, str(v), ha="center", va="center", fontsize=8,
                    color="white" if v > 0.6 * max(1, sum(row)) else "black")
    ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("expert")
    ax.set_title(f"guide_pick guiding, held-out episodes: {backbone}")
    save_figure(fig, path)


def strips_figure(task: str, backbone: str, observed: dict, path: Path) -> None:
    """What the policy saw in a successful and a failed trial: both images of each kept frame side by side
    (left | right, or RGB | depth), the action taken under each, the chosen grasp marked on cobot_grasp's RGB."""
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
        row[0].text(-0.05, 0.5, f"{kind}\ntrial {strip.trial}\n{strip.outcome}", transform=row[0].transAxes,
                    ha="right", va="center", fontsize=8)
    fig.suptitle(f"{task}, {backbone}: what the policy saw ({'left | right' if task == 'guide_pick' else 'RGB | depth'})"
                 ", and what it did", fontsize=9)
    save_figure(fig, path)


def comparison_section(tasks: dict[str, dict], decimals: int) -> tuple[list[str], list[dict]]:
    """All backbones on every task in one table, ranked by their mean rank over the tasks."""
    ranks = {}
    for task, metrics in tasks.items():
        ev = metrics["evaluate"]
        # ties share the better rank
        ranks[task] = shared_ranks({b: ev[b]["success_rate"] for b in ev})
    mean_rank = {b: sum(r[b] for r in ranks.values()) / len(ranks) for b in ranks["guide_pick"]}
    order = sorted(mean_rank, key=lambda b: (mean_rank[b], ranks["guide_pick"][b]))
    lines = ["## Backbone comparison across the tasks", "",
             "The same frozen trunks, seeds, data and training budget on every task; each task's own evaluated "
             "head. cobot_grasp_hard is cobot_grasp in harder scenes (its section below says how). Rank 1 is the "
             "best success within the task; ties share a rank. Images / s: each features stage's own rate, its "
             "images over the time of their trunk passes (the compilation and the statistics pass before them "
             "left out), "
             "on whichever machine ran it (`make bench` times this machine's trunks). Paper columns: the "
             "backbones each paper compared (real robot, ImageNet weights).", "",
             "| backbone | weights | precision | "
             + " | ".join(f"{t} {'seen / unseen | ' if t != 'guide_pick' else ''}success | rank" for t in tasks)
             + " | mean rank | images / s (" + " / ".join(tasks) + ") | in paper |",
             "|---|---|---|" + "---|" * (sum(3 if t != "guide_pick" else 2 for t in tasks) + 3)]
    rows = []
    for b in order:
        feats = {t: m["features"][b] for t, m in tasks.items()}
        # one value where every task's features agree, else each task's, in the tables' order
        weights, precision = (_same_or_each([str(f[key]) for f in feats.values()]) for key in ("weights", "precision"))
        papers = [name for name, tested in (("1", b in PAPER_GUIDE_PICK["table1"]), ("2", b in PAPER_COBOT)) if tested]
        cells, row = [], {"backbone": b, "weights": weights, "precision": precision}
        for t, m in tasks.items():
            e = m["evaluate"][b]
            if t != "guide_pick":
                sets = e["by_object_set"]
                cells.append(f"{_pct(sets['seen']['success_rate'], decimals)} / "
                             f"{_pct(sets['unseen']['success_rate'], decimals)}")
            cells += [cell(e, decimals), str(ranks[t][b])]
            row |= {f"{t}_success_rate": e["success_rate"], f"{t}_rank": ranks[t][b],
                    f"{t}_images_per_second": feats[t]["images_per_second"]}
        lines.append(f"| {b} | {weights} | {precision} | " + " | ".join(cells)
                     + f" | {mean_rank[b]:.1f} | " + " / ".join(f"{f['images_per_second']:.0f}" for f in feats.values())
                     + f" | {', '.join('paper ' + p for p in papers) or ('control, no CNN' if b in CONTROLS else 'no')} |")
        rows.append(row | {"mean_rank": mean_rank[b]})
    lines += ["", "![success against feature cost](figures/comparison_success_vs_cost.png)", ""]
    return lines, rows


def strips_lines(root: Path, task: str, backbone: str, figures: Path) -> list[str]:
    """The best backbone's observation strips as a figure, and the line that shows it."""
    observed = strips.load(root / "data" / "strips" / task / f"{backbone}.npz")
    if not observed:
        return []
    name = f"{task}_observations"
    strips_figure(task, backbone, observed, figures / f"{name}.png")
    which = "longest" if task == "guide_pick" else "first"
    shown = " and ".join(f"the {which} {'successful' if kind == 'success' else 'failed'} trial (trial {strip.trial}: "
                         f"{strip.outcome})" for kind, (strip, _) in observed.items())
    return [f"What the best backbone's policy ({backbone}, evaluated head) saw and did, in {shown}:", "",
            f"![observations](figures/{name}.png)", ""]


def task_comparison(root: Path, task: str, evaluate: dict, head_key: str, paper_ranking: list[str], paper: str,
                    random_weights: bool, settings, plots: Path) -> tuple[list[str], list[str]]:
    """A task's backbones ranked, every two compared on the same trials (written to <task>_pairwise.csv), and
    the lines on which gaps are real, what a CNN adds and the ranking beside the paper's; (lines, ranked)."""
    ranked = ranked_by_success(evaluate)
    pairs = compare.pairwise(compare.outcomes(root, {b: (task, b, evaluate[b][head_key]) for b in ranked}))
    store.write_csv(plots / f"{task}_pairwise.csv", pairs)
    lines = significance_lines(task, ranked, pairs, settings.decimals)
    rates = {b: evaluate[b]["success_rate"] for b in ranked}
    lines += control_lines(task, ranked, pairs, rates, settings.decimals)
    return lines + ranking_lines(ranked, rates, paper_ranking, paper, random_weights), ranked


def write(root: Path, settings, profile: str, look, physics) -> None:
    """The report from the metrics, with the run's cobot_grasp_hard.look and cobot_grasp_physics params, which
    say how the harder scenes look and how long a lifted object must stay held."""
    root = Path(root)
    figures, plots = root / "reports" / "figures", root / "reports" / "plots" / "report"
    guide = load_metrics(root, "guide_pick", BACKBONES)
    cobot = load_metrics(root, "cobot_grasp", BACKBONES)
    hard = load_metrics(root, "cobot_grasp_hard", BACKBONES)
    random_weights = any(m["features"][b]["weights"] == "random" for m in (guide, cobot, hard) for b in BACKBONES)

    tasks = {"guide_pick": guide, "cobot_grasp": cobot, "cobot_grasp_hard": hard}
    overview, rows = comparison_section(tasks, settings.decimals)
    cost_figure(tasks, figures / "comparison_success_vs_cost.png")
    store.write_csv(plots / "comparison.csv", rows)

    guide_lines, rows = guide_pick_section(guide, settings.decimals)
    success_figure(guide, figures / "guide_pick_success_by_distance.png")
    store.write_csv(plots / "guide_pick_success_by_distance.csv", rows)
    lines, ranked = task_comparison(root, "guide_pick", guide["evaluate"], "pick_head", PAPER_GUIDE_PICK_RANKING,
                                    "paper 1's Table 1 (test MSE of the picking head)", random_weights, settings, plots)
    confusion_figure(guide["train"][ranked[0]], ranked[0], figures / "guide_pick_confusion.png")
    guide_lines += lines + ["Guiding confusion of the best backbone on held-out episodes:", "",
                            "![guiding confusion](figures/guide_pick_confusion.png)", ""]
    guide_lines += strips_lines(root, "guide_pick", ranked[0], figures)

    counts = compare.trials(root, "cobot_grasp", BACKBONES[0])["objects"]
    cobot_lines, scenes = [], cobot_scenes(look, (int(counts.min()), int(counts.max())))
    for task, metrics in (("cobot_grasp", cobot), ("cobot_grasp_hard", hard)):
        lines, rows = cobot_section(task, metrics, scenes[task], physics.moves.lifted_hold, settings.decimals)
        cobot_sets_figure(task, metrics, figures / f"{task}_seen_unseen.png")
        cobot_curves_figure(root, task, metrics, figures / f"{task}_learning_curves.png")
        store.write_csv(plots / f"{task}_by_object_set.csv", rows)
        if task == "cobot_grasp_hard":
            variant_lines, rows = variants_lines(root, cobot, hard, settings.decimals)
            store.write_csv(plots / "cobot_grasp_variants.csv", rows)
            lines += variant_lines
        compared, ranked = task_comparison(root, task, metrics["evaluate"], "head", PAPER_COBOT_RANKING,
                                           "paper 2's real robot (accuracy over its seen and unseen episodes)",
                                           random_weights, settings, plots)
        cobot_lines += lines + compared + strips_lines(root, task, ranked[0], figures)

    lines = ["# pickbench results", "",
             f"Generated by `dvc repro` (stage `report`) from `reports/metrics/` and the per-trial outcomes in "
             f"`reports/plots/evaluate/`, on the `{profile}` profile. The papers' numbers are their real-robot "
             "results, shown for reference.", ""]
    lines += overview + guide_lines + cobot_lines
    store.atomic_write_bytes(root / "reports" / "README.md", ("\n".join(lines) + "\n").encode())
