"""cobot_grasp's sections of reports/README.md (plain and harder scenes): success on the seen, unseen and wide
object sets beside paper 2's real robot, by object, the learning curves, the head variants; paper 2's numbers are
the constants below."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

from pickbench.core.errors import DataError
from pickbench.core.schema import COBOT_OBJECT_SETS
from pickbench.results import compare
from pickbench.results.tables import (INTERVAL, cell, features_table, p_text, percent, plt, ranked_by_success,
                                      save_figure, seed_cell, seeds_text)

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
PAPER_COBOT_RANKING = sorted(PAPER_COBOT,
                             key=lambda b: -sum(PAPER_COBOT[b][k] * n for k, n in PAPER_COBOT_EPISODES.items()))
COBOT_HEADS = {
    "projection-rotation": "projection, wrist angles",
    "projection-fixed": "projection, fixed wrist (paper's action)",
    "paper-rotation": "paper's output CNN, wrist angles",
    "paper-fixed": "paper's output CNN, fixed wrist (paper's system)",
}


def sets_text(by_object_set: dict, decimals: int) -> str:
    """'seen / unseen / wide' success of one head, the sets it was evaluated on."""
    return " / ".join(percent(by_object_set[name]["success_rate"], decimals) for name in COBOT_OBJECT_SETS
                      if name in by_object_set)


SETS_HEADER = " / ".join(COBOT_OBJECT_SETS)


def cobot_sets_figure(task: str, metrics: dict, path: Path) -> None:
    """Success on each object set per backbone (primary head) with bars of the interval over training seeds and
    trials, beside the paper's real robot (seen and unseen)."""
    ev = metrics["evaluate"]
    fig, ax = plt.subplots(figsize=(11, 4))
    names = [name for name in COBOT_OBJECT_SETS if name in next(iter(ev.values()))["by_object_set"]]
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        xs = [i + (k - (len(names) - 1) / 2) * width for i in range(len(ev))]
        entries = [ev[b]["by_object_set"][name] for b in ev]
        rates = [100 * e["success_rate"] for e in entries]
        errors = [[100 * (e["success_rate"] - e["ci95"][0]) for e in entries],
                  [100 * (e["ci95"][1] - e["success_rate"]) for e in entries]]
        ax.bar(xs, rates, width, yerr=errors, capsize=3, label=f"{name} objects (ours)")
        tested = [(x, b) for x, b in zip(xs, ev) if b in PAPER_COBOT and name in PAPER_COBOT[b]]
        ax.scatter([x for x, _ in tested], [100 * PAPER_COBOT[b][name] for _, b in tested], marker="_", s=400,
                   color="black", zorder=3, label="paper 2, real robot" if k == 0 else None)
    ax.set_xticks(range(len(ev)), [f"{b}\n({metrics['features'][b]['weights']})" for b in ev], fontsize=8)
    ax.set_ylabel("grasp success (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title(f"{task}: success by object set, head {next(iter(ev.values()))['head']}\n({INTERVAL})", fontsize=10)
    save_figure(fig, path)


def mean_curve(root: Path, task: str, backbone: str, train: dict):
    """A pair's learning curve of its evaluated head (train: its train metrics): the mean accuracy over its
    training seeds' curves at each session and episode."""
    import pandas as pd

    curves = []
    for seed in train["seeds"]:
        curve = root / "reports" / "plots" / "train" / f"{task}-{backbone}" / f"seed{seed}" / f"{train['head']}.csv"
        if not curve.exists():
            raise DataError(f"{curve} is missing; rerun train@{task}-{backbone}")
        curves.append(pd.read_csv(curve))
    return pd.concat(curves).groupby(["session", "episode"], as_index=False)["accuracy"].mean()


def cobot_curves_figure(root: Path, task: str, metrics: dict, path: Path) -> None:
    """Accuracy over both training sessions (the evaluated head), as paper 2's Figs. 7 and 8: each backbone's
    mean over its training seeds' curves."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for b, t in metrics["train"].items():
        table = mean_curve(root, task, b, t)
        for ax, session in zip(axes, (1, 2)):
            part = table[table["session"] == session]
            ax.plot(part["episode"], 100 * part["accuracy"].rolling(5, min_periods=1).mean(), label=b)
    for ax, title in zip(axes, ("session 1: from scratch", "session 2: reward shaping")):
        ax.set_title(title)
        ax.set_xlabel("episode")
    seeds = sorted({len(t["seeds"]) for t in metrics["train"].values()})
    axes[0].set_ylabel("held-out accuracy, eq. 3 (%, mean of 5)")
    fig.suptitle(f"{task}: each backbone's mean over its {' / '.join(map(str, seeds))} training seeds' curves",
                 fontsize=10)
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
    """A cobot_grasp variant's section of the report: success by object set, every head, failures, success by
    object, training, data and features; and its rows for the per-object-set table."""
    feats, ev = metrics["features"], metrics["evaluate"]
    first = next(iter(ev.values()))
    ranked = ranked_by_success(ev)
    lines, rows = _success_lines(task, ev, feats, ranked, scenes, held, decimals)
    lines += _heads_lines(ev, ranked, decimals) + _objects_lines(ev, ranked, first["head"], decimals)
    lines += _training_lines(task, metrics["train"], feats, ranked, decimals)
    lines += ["### Data and features", "",
              f"Demonstrations: {metrics['demos']['episodes']} scenes of the seen objects, each rendered once (RGB "
              f"and depth) and grasped once by an oracle at the true centre of an object, turned across its narrowest "
              f"width: {percent(metrics['demos']['expert_success_rate'], decimals)} lifted and held."
              + _distractors_sentence(metrics["demos"]), ""] + features_table(feats, ranked, "RGB + depth")
    return lines, rows


def _success_lines(task: str, ev: dict, feats: dict, ranked: list[str], scenes: str, held: float,
                   decimals: int) -> tuple[list[str], list[dict]]:
    """How the variant was evaluated, and each backbone's success by object set beside paper 2's."""
    first = next(iter(ev.values()))
    primary = first["head"]
    sets, seeds = first["by_object_set"], len(first["by_seed"])
    lines = [f"## {task}: {COBOT_TITLES[task]}", ""]
    hold = "a second" if held == 1 else f"{held:g} s"
    lines += [f"Each backbone's heads trained with {seeds} training seeds, each seed's heads on "
              f"{sets['seen']['trials'] // seeds} fresh scenes of seen objects, "
              f"{sets['unseen']['trials'] // seeds} of unseen objects and {sets['wide']['trials'] // seeds} of the "
              f"wide set's (many other shapes), each of its own (scene i of a seed the same for "
              f"every backbone), {first['trials']} per backbone in all ({scenes}); the policy sees only the RGB "
              f"and depth images; every grasp is executed in physics and counts only when an object is lifted "
              f"and still held {hold} later. Evaluated head: {COBOT_HEADS[primary]}. Success is pooled over the seeds' "
              f"scenes; brackets: {INTERVAL}; per seed: each training seed's success.", ""]
    lines += [f"| backbone | weights | seen | unseen | wide | total | per seed ({seeds_text(first)}) | paper 2, real "
              "robot: seen / unseen |", "|---|---|---|---|---|---|---|---|"]
    rows = []
    for b in ranked:
        by = ev[b]["by_object_set"]
        ref = PAPER_COBOT.get(b)
        lines.append(f"| {b} | {feats[b]['weights']} | {cell(by['seen'], decimals)} | {cell(by['unseen'], decimals)} "
                     f"| {cell(by['wide'], decimals)} | {cell(ev[b], decimals)} | {seed_cell(ev[b])} | "
                     + (f"{percent(ref['seen'], 1)} / {percent(ref['unseen'], 1)} (ImageNet)" if ref else "not tested")
                     + " |")
        rows += [{"backbone": b, "weights": feats[b]["weights"], "head": primary, "object_set": name,
                  "success_rate": by[name]["success_rate"], "trials": by[name]["trials"],
                  "ci_low": by[name]["ci95"][0], "ci_high": by[name]["ci95"][1]} for name in by]
    lines += ["", f"![success by object set](figures/{task}_object_sets.png)", ""]
    return lines, rows


def _heads_lines(ev: dict, ranked: list[str], decimals: int) -> list[str]:
    """Every head's success on the same scenes, and why each head's grasps failed."""
    heads = list(next(iter(ev.values()))["by_head"])
    lines = [f"### Every head on the same scenes ({SETS_HEADER})", "",
             "Each scene is rebuilt from its seed for every head's grasp, so every head grasps the same trial. "
             "The paper's action space is a fixed wrist; the rotation variant chooses among "
             "wrist angles as well (one Q-map per angle).", "",
             "| backbone | " + " | ".join(COBOT_HEADS[h] for h in heads) + " |", "|---|" + "---|" * len(heads)]
    for b in ranked:
        cells = [sets_text(ev[b]["by_head"][h]["by_object_set"], decimals) for h in heads]
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    lines += ["", "### Why grasps failed", "", "| backbone | " + " | ".join(COBOT_HEADS[h] for h in heads) + " |",
              "|---|" + "---|" * len(heads)]
    for b in ranked:
        cells = [", ".join(f"{k} {v}" for k, v in ev[b]["by_head"][h]["failures"].items()) or "none" for h in heads]
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    return lines


def _objects_lines(ev: dict, ranked: list[str], primary: str, decimals: int) -> list[str]:
    """The evaluated head's success on each object of the sets, and every backbone's failures on it."""
    lines = ["", f"### Success by object ({primary}; the object nearest the chosen grasp)", "",
             "Objects in the order of their sets; a blank cell: no grasp of that backbone went for the object. The "
             "last column counts the failures of every backbone's evaluated head on that object, by reason.", "",
             "| object | set | " + " | ".join(ranked) + " | why it failed (every backbone) |",
             "|---|---|" + "---|" * (len(ranked) + 1)]
    for name, members in next(iter(ev.values()))["object_sets"].items():
        for o in members:
            failures = Counter()
            for b in ranked:
                failures.update(ev[b]["failures_by_object"].get(o, {}))
            why = ", ".join(f"{reason} {n}" for reason, n in failures.most_common())
            lines.append(f"| {o} | {name} | " + " | ".join(cell(ev[b]["by_object"][o], decimals)
                                                          if o in ev[b]["by_object"] else "" for b in ranked)
                         + f" | {why} |")
    return lines


def _training_lines(task: str, train: dict, feats: dict, ranked: list[str], decimals: int) -> list[str]:
    """Each backbone's training: held-out hit rate per head, loss, seconds per step beside paper 2's Table 2."""
    trained = next(iter(train.values()))
    variants = list(trained["by_head"])
    lines = ["", "### Training (cached features, eq. 3 from the stored object positions)", "",
             f"Session 1 from scratch, then session 2 with demonstration through reward shaping; "
             f"{trained['episodes']} episodes per head in all (paper 2: 1000 and 250). Held-out "
             "hit rate: the greedy action on held-out demo scenes earns eq. 3's reward (no physics). Seconds per "
             "step: the head's on cached features, and the trunk's per RGB-D pair at the features stage's rate; "
             f"the paper's include its trunks. Every number of ours is the mean over the {len(trained['seeds'])} "
             "training seeds' trainings.", "",
             "| backbone | " + " | ".join(f"{h}: hit rate" for h in variants)
             + " | final loss | forward / backward s per step "
             f"(head; trunk per RGB-D pair) | training s per seed ({len(variants)} heads), of the stage | paper 2 Table 2: "
             "forward / backward s |",
             "|---|" + "---|" * (len(variants) + 4)]
    for b in ranked:
        t = train[b]
        trunk = 2.0 / feats[b]["images_per_second"]
        ref = PAPER_COBOT.get(b)
        lines.append(f"| {b} | "
                     + " | ".join(percent(t["by_head"][h]["train_success_rate"], decimals) for h in variants)
                     + f" | {t['final_loss']:.2e} | {t['forward_seconds']:.4f} / {t['backward_seconds']:.4f}; "
                     f"{trunk:.3f} | {sum(m['seconds'] for m in t['by_seed']) / len(t['by_seed']):.0f}, "
                     f"{t['seconds']:.0f} | "
                     + (f"{ref['forward_s']:.3f} / {ref['backward_s']:.3f}" if ref else "not tested") + " |")
    return lines + ["", f"![learning curves](figures/{task}_learning_curves.png)", ""]


def variants_lines(root: Path, plain: dict, hard: dict, decimals: int) -> tuple[list[str], list[dict]]:
    """Each backbone in both cobot_grasp variants, on trials with the same objects: the change in success and
    whether it is real (the seed-aware paired test, Holm-corrected over the backbones)."""
    ranked = ranked_by_success(hard["evaluate"])
    # Every backbone of both variants on the same scenes of the same training seeds (checked), so each
    # backbone's two runs pair up.
    variants = (("cobot_grasp", plain), ("cobot_grasp_hard", hard))
    outcomes = compare.outcomes(root, {f"{task}-{b}": (task, b, m["evaluate"][b]["head"])
                                       for task, m in variants for b in ranked})
    tests = [compare.paired(outcomes[f"cobot_grasp_hard-{b}"], outcomes[f"cobot_grasp-{b}"],
                            f"cobot_grasp variants {b}") for b in ranked]
    adjusted, per_trial = compare.holm([t["p"] for t in tests]), compare.holm([t["mcnemar_p"] for t in tests])
    lines = ["### Both variants: what the harder scenes cost each backbone", "",
             "The same trial seeds and training seeds in both variants, so the same objects in the same places for "
             "heads trained with the same seed: each backbone's two runs are compared by the seed-aware paired "
             "bootstrap (training seeds, then trials), with Holm's correction over the backbones; **bold** where "
             "the change is significant. The per-trial McNemar columns of `plots/report/cobot_grasp_variants.csv` "
             "ignore training variation. Ranked by the harder variant.", "",
             f"| backbone | plain: {SETS_HEADER} | plain total | hard: {SETS_HEADER} | hard total | change, points "
             "(adjusted p) |", "|---|---|---|---|---|---|"]
    rows = []
    for b, test, p_holm, mcnemar_holm in zip(ranked, tests, adjusted, per_trial):
        e, h = plain["evaluate"][b], hard["evaluate"][b]
        shift = f"{100 * test['difference']:+.{decimals}f} ({p_text(p_holm)})"
        split = {k: sets_text(m["by_object_set"], decimals) for k, m in (("plain", e), ("hard", h))}
        lines.append(f"| {b} | {split['plain']} | {cell(e, decimals)} | {split['hard']} | {cell(h, decimals)} | "
                     + (f"**{shift}**" if p_holm < compare.ALPHA else shift) + " |")
        rows.append({"backbone": b, "plain_success_rate": e["success_rate"], "hard_success_rate": h["success_rate"],
                     "change": test["difference"], "ci_low": test["ci_low"], "ci_high": test["ci_high"],
                     "p": test["p"], "p_holm": p_holm, "significant": p_holm < compare.ALPHA,
                     "plain_only": test["b_only"], "hard_only": test["a_only"], "mcnemar_p": test["mcnemar_p"],
                     "mcnemar_p_holm": mcnemar_holm})
    return lines + [""], rows
