"""The whole pipeline on the tiny profile, by `dvc repro`, in a temporary copy of the repository. The
experiments at the end run one after another in a copy of their own (pytest-xdist keeps their group in one
test process)."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from pickbench.core import config, strips
from pickbench.core.machine import resolve_device, resolve_precision
from pickbench.core.schema import BACKBONES, CONTROLS  # every backbone runs on every task
from pickbench.tasks import FAMILY, TASKS
from pickbench.tasks.cobot_grasp import world as cobot_grasp
from tools import repro, sweeps

from conftest import copy_repo, run

COBOT_TASKS = [task for task in TASKS if task.startswith("cobot_grasp")]


EXPERIMENTS = pytest.mark.xdist_group("experiments")


@pytest.fixture(scope="module")
def experiments(tiny_run, tmp_path_factory):
    """The copy of the reproduced tiny pipeline that the experiment tests below change, in their order."""
    return copy_repo(tiny_run, tmp_path_factory.mktemp("experiments") / "pickbench")


def _metrics(repo, stage, name):
    return json.loads((repo / "reports" / "metrics" / stage / f"{name}.json").read_text())


def test_demos_metrics(reproduced):
    demos = _metrics(reproduced, "demos", "guide_pick")
    for key in ("episodes", "samples", "expert_success_rate", "seconds"):
        assert key in demos
    assert demos["episodes"] == 10 and demos["samples"] > demos["episodes"]
    assert demos["expert_success_rate"] >= 0.75


@pytest.mark.parametrize("backbone", BACKBONES)
def test_features_train_and_evaluate_metrics(reproduced, backbone):
    f = _metrics(reproduced, "features", f"guide_pick-{backbone}")
    assert f["weights"] in (("none",) if backbone in CONTROLS else ("imagenet", "random")) and f["dtype"] == "float16"
    assert f["images_per_second"] > 0 and len(f["feature_shape"]) == 3
    t = _metrics(reproduced, "train", f"guide_pick-{backbone}")
    for key in ("guide_accuracy", "pick_joint_mae_deg", "pick_mse", "epoch_seconds"):
        assert isinstance(t[key], float)
    assert 0.0 <= t["guide_accuracy"] <= 1.0
    params = config.load(["train", "features"], reproduced / "params.yaml")
    trains = params.train
    # On a machine without a GPU, `device: auto` trains and runs the trunks on the CPU, and says so.
    assert f["device"] == resolve_device(params.features.device) and t["device"] == resolve_device(trains.device)
    assert t["projection_precision"] == resolve_precision(trains.guide_pick.precision, t["device"])
    _trained_once_per_seed(reproduced, "guide_pick", backbone, t, "guide_accuracy")
    e = _metrics(reproduced, "evaluate", f"guide_pick-{backbone}")
    assert e["trials"] == 6 and set(e["by_distance"]) == {"0.5", "1.0", "1.5"}  # 2 seeds x 3 distances
    assert all(e["by_distance"][d]["trials"] == 2 for d in e["by_distance"])
    successes = round(e["success_rate"] * e["trials"])
    assert sum(e["failures"].values()) == e["trials"] - successes
    assert e["ci95"][0] <= e["success_rate"] <= e["ci95"][1]
    assert set(e["by_pick_head"]) == {"paper", "projection"}
    _agree_with_the_trials(reproduced, f"guide_pick-{backbone}", e, "by_pick_head", e["pick_head"],
                           lambda head: f"outcome_{head}")


SEEDS = [0, 1]  # the tiny profile's train.seeds


def _trained_once_per_seed(repo, task: str, backbone: str, t: dict, key: str) -> None:
    """A train stage's heads: one checkpoint per training seed, each seed's metrics, and their mean on top."""
    assert t["seeds"] == SEEDS and [m["seed"] for m in t["by_seed"]] == SEEDS
    assert sorted(p.name for p in (repo / "data" / "models" / task / backbone).iterdir()) == ["seed0.pt", "seed1.pt"]
    assert t[key] == pytest.approx(np.mean([m[key] for m in t["by_seed"]]))


def _agree_with_the_trials(repo, pair: str, e: dict, heads: str, primary: str, column) -> None:
    """An evaluation's metrics are its per-trial rows counted: each head's successes and failures by reason, each
    training seed's success, and the top-level figures the primary head's."""
    rows = pd.read_csv(repo / "reports" / "plots" / "evaluate" / f"{pair}.csv")
    assert len(rows) == e["trials"] and sorted(set(rows["seed"])) == SEEDS
    for head, summary in e[heads].items():
        outcomes = rows[column(head)]
        assert summary["success_rate"] == pytest.approx((outcomes == "success").mean()), head
        assert summary["failures"] == outcomes[outcomes != "success"].value_counts().to_dict(), head
        by_seed = (outcomes == "success").groupby(rows["seed"])
        assert summary["by_seed"] == [{"seed": s, "success_rate": pytest.approx(by_seed.mean()[s]),
                                       "trials": int(by_seed.size()[s])} for s in SEEDS], head
        assert summary["ci95"][0] <= summary["success_rate"] <= summary["ci95"][1]
    for key, value in e[heads][primary].items():
        assert e[key] == value, key


@pytest.mark.parametrize("task", ["guide_pick", "cobot_grasp_hard"])
def test_the_stored_features_are_the_trunk_s_maps_of_the_demo_images_in_order(reproduced, task):
    import torch

    from pickbench.core import store
    from pickbench.vision import features
    from pickbench.vision.backbones import params_trunk

    backbone = "mobilenet_v2"
    params = config.load(["seed", "features", "backbones"], reproduced / "params.yaml", backbones=(backbone,))
    folder = reproduced / "data" / "features" / task / backbone
    trunk = params_trunk(backbone, params)
    assert trunk.fingerprint == store.read_manifest(folder)["fingerprint"]  # the stage's trunk, weights and all
    encoder = features.PairEncoder(trunk, features.load_stats(folder, trunk.channels), params.features.batch_size)
    pairs = store.read_all(reproduced / "data" / "demos" / task, ["images"])["images"]
    stored = store.read_all(folder, ["features"])["features"]
    assert len(stored) == len(pairs)
    for k in (0, len(pairs) // 2, len(pairs) - 1):  # the first, a middle and the last pair: other shards
        torch.testing.assert_close(torch.from_numpy(stored[k:k + 1]).float(), encoder(pairs[k:k + 1]),
                                   atol=2e-2, rtol=1e-2)


@pytest.mark.parametrize("task", COBOT_TASKS)
def test_cobot_demos_metrics(reproduced, task):
    demos = _metrics(reproduced, "demos", task)
    assert demos["episodes"] == demos["samples"] == 24
    assert demos["expert_success_rate"] >= 0.9 and sum(demos["oracle_outcomes"].values()) == 24


@pytest.mark.parametrize("task", COBOT_TASKS)
@pytest.mark.parametrize("backbone", BACKBONES)
def test_cobot_features_train_and_evaluate_metrics(reproduced, task, backbone):
    f = _metrics(reproduced, "features", f"{task}-{backbone}")
    assert f["weights"] in (("none",) if backbone in CONTROLS else ("imagenet", "random")) and f["dtype"] == "float16" and f["samples"] == 24
    t = _metrics(reproduced, "train", f"{task}-{backbone}")
    for key in ("episodes", "final_loss", "train_success_rate", "forward_seconds", "backward_seconds"):
        assert key in t
    assert t["episodes"] == 30 and t["head"] == "projection-rotation"
    params = config.load(["train", "features"], reproduced / "params.yaml")
    trains = params.train
    assert f["device"] == resolve_device(params.features.device) and t["device"] == resolve_device(trains.device)
    assert t["precision"] == resolve_precision(trains.cobot_grasp.precision, t["device"])
    assert set(t["by_head"]) == {"projection-rotation", "projection-fixed", "paper-fixed"}
    _trained_once_per_seed(reproduced, task, backbone, t, "train_success_rate")
    for seed in SEEDS:
        curve = reproduced / "reports" / "plots" / "train" / f"{task}-{backbone}" / f"seed{seed}" / "projection-rotation.csv"
        assert curve.read_text().splitlines()[0] == "session,episode,loss,accuracy,epsilon"
    e = _metrics(reproduced, "evaluate", f"{task}-{backbone}")  # 2 seeds x (2 seen + 1 unseen + 1 wide)
    assert e["trials"] == 8 and {name: s["trials"] for name, s in e["by_object_set"].items()} == {
        "seen": 4, "unseen": 2, "wide": 2}
    world = config.load(["cobot_grasp"], reproduced / "params.yaml").cobot_grasp
    assert e["object_sets"] == {name: list(getattr(world, name)) for name in ("seen", "unseen", "wide")}
    failed = [reason for reason in e["failures"] for _ in range(e["failures"][reason])]
    assert sorted(r for f in e["failures_by_object"].values() for r, n in f.items() for _ in range(n)) == sorted(failed)
    assert set(e["failures"]) <= set(cobot_grasp.REASONS) - {"success"}
    assert set(e["by_head"]) == set(t["by_head"])
    assert np.isfinite(t["final_loss"]) and 0 <= t["train_success_rate"] <= 1
    _agree_with_the_trials(reproduced, f"{task}-{backbone}", e, "by_head", e["head"], lambda head: f"{head}_outcome")


def test_every_stage_records_its_peak_memory(reproduced):
    files = sorted((reproduced / "reports" / "metrics").glob("*/*.json"))
    assert len(files) == len(TASKS) * (1 + 3 * len(BACKBONES))  # demos per task; features, train, evaluate per pair
    for path in files:
        assert 50 < json.loads(path.read_text())["peak_rss_mib"] < 4096, path


@pytest.mark.parametrize("task", TASKS)
def test_evaluate_keeps_what_the_policy_saw_in_a_success_and_a_failure(reproduced, task):
    trials = pd.read_csv(reproduced / "reports" / "plots" / "evaluate" / f"{task}-mobilenet_v2.csv")
    head = _metrics(reproduced, "evaluate", f"{task}-mobilenet_v2")["pick_head" if task == "guide_pick" else "head"]
    outcomes = list(trials[f"outcome_{head}" if task == "guide_pick" else f"{head}_outcome"])
    observed = strips.load(reproduced / "data" / "strips" / task / "mobilenet_v2.npz")
    params = yaml.safe_load((reproduced / "params.yaml").read_text())
    side = params[FAMILY[task]]["camera"]["size"] // strips.SCALE  # the frames are kept at a reduced size
    assert set(observed) == {"success" if o == "success" else "failure" for o in outcomes}
    for kind, (strip, steps) in observed.items():
        assert outcomes[strip.trial] == strip.outcome and (strip.outcome == "success") == (kind == "success")
        assert strip.frames.dtype == np.uint8 and strip.frames.shape[1:] == (2, side, side, 3)
        assert len(strip.frames) == len(strip.actions) == len(steps) <= strips.MAX_FRAMES
        if task == "guide_pick":  # a frame per step (thinned evenly), the last where the trial ended
            assert list(steps) == sorted(set(steps)) and steps[-1] - trials["steps"][strip.trial] in (-1, 0)
            same_kind = [s for s, o in zip(trials["steps"], outcomes) if (o == "success") == (kind == "success")]
            assert trials["steps"][strip.trial] == max(same_kind)  # the longest trial of its kind
        else:  # the chosen cell marked inside the image
            assert ((0 <= strip.marks) & (strip.marks < side)).all()


def test_make_repro_records_its_wall_time_and_a_later_call_with_nothing_to_run_keeps_it(reproduced_copy, env):
    """The tiny run is make repro's command (tools/repro.py): one call from nothing, timed past the stages' own
    seconds; a second call, with nothing left to run, leaves the repro as it was timed."""
    runs = repro.read_runs(reproduced_copy / repro.RUNS)
    stages = sum(json.loads(path.read_text()).get("seconds", 0.0)
                 for path in (reproduced_copy / "reports" / "metrics").glob("*/*.json"))
    assert [(r["returncode"], r["data_empty"], r["dvc_cache_empty"], r["profile"]) for r in runs] == \
        [(0, True, True, "tiny")]
    assert runs[0]["lock"] == repro.lock_md5(reproduced_copy / "dvc.lock") and runs[0]["seconds"] > stages
    run([sys.executable, "-m", "tools.repro"], reproduced_copy, env)
    runs = repro.read_runs(reproduced_copy / repro.RUNS)
    assert len(runs) == 2 and not runs[1]["data_empty"] and runs[1]["lock"] == runs[1]["lock_before"] == \
        runs[0]["lock"]
    timed = repro.timed_repro(runs, repro.lock_md5(reproduced_copy / "dvc.lock"))
    assert (timed["calls"], timed["minutes"], timed["profile"]) == (1, runs[0]["seconds"] / 60, "tiny")


def test_the_summary_holds_each_pair_s_headline_results(reproduced):
    summary = json.loads((reproduced / "reports" / "metrics" / "summary.json").read_text())
    assert set(summary) == set(TASKS)
    for task in TASKS:
        assert set(summary[task]) == set(BACKBONES)
        for backbone in BACKBONES:
            e, s = _metrics(reproduced, "evaluate", f"{task}-{backbone}"), summary[task][backbone]
            by = "by_distance" if task == "guide_pick" else "by_object_set"
            assert s == {"success_rate": e["success_rate"], "ci95": e["ci95"],
                         by: {k: v["success_rate"] for k, v in e[by].items()}}


@EXPERIMENTS
def test_a_rerun_with_the_same_results_leaves_dvc_metrics_diff_silent(experiments, env):
    """Timings and memory are in the stages' own files, outputs rather than metrics: a rerun that changes only
    them shows no metrics difference. The copy's state is committed first, as a user's results would be."""
    git = ["git", "-c", "user.email=test@pickbench", "-c", "user.name=test"]
    run(git + ["add", "-A"], experiments, env)
    run(git + ["commit", "-q", "-m", "the tiny results"], experiments, env)
    before = _metrics(experiments, "evaluate", "guide_pick-pixels")["seconds"]
    run(["dvc", "repro", "-f", "-s", "evaluate@guide_pick-pixels"], experiments, env)
    run(["dvc", "repro", "-f", "-s", "report"], experiments, env)
    assert _metrics(experiments, "evaluate", "guide_pick-pixels")["seconds"] != before  # it did run again
    assert run(["dvc", "metrics", "diff"], experiments, env).strip() == ""


def test_report_shows_every_backbone_beside_the_paper(reproduced):
    text = (reproduced / "reports" / "README.md").read_text()
    overview = text.split("## Backbone comparison across the tasks")[1].split("\n## ")[0]
    for backbone in BACKBONES:
        assert f"| {backbone} |" in overview
    assert "paper 1, real robot" in text and "43/55" in text
    assert "76.3 % / 89.9 %" in text  # paper 2's MobileNet, seen / unseen
    assert text.count("not tested") >= 2 * 3  # each paper's table marks the backbones it did not compare
    for task in TASKS:
        assert f"### Which gaps are real ({task})" in text
        assert f"**What a CNN adds ({task}).** The pixels control" in text
    for name in ("comparison_success_vs_cost", "guide_pick_success_by_distance", "guide_pick_confusion",
                 "cobot_grasp_object_sets", "cobot_grasp_learning_curves", "guide_pick_observations",
                 "cobot_grasp_observations", "cobot_grasp_hard_object_sets", "cobot_grasp_hard_learning_curves",
                 "cobot_grasp_hard_observations", "seeds_by_backbone"):
        assert (reproduced / "reports" / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert f"figures/{name}.png" in text


@pytest.mark.parametrize("task", TASKS)
def test_report_pairwise_tests_read_the_per_trial_outcomes(reproduced, task):
    pairs = pd.read_csv(reproduced / "reports" / "plots" / "report" / f"{task}_pairwise.csv")
    assert len(pairs) == len(BACKBONES) * (len(BACKBONES) - 1) // 2
    trials = len(pd.read_csv(reproduced / "reports" / "plots" / "evaluate" / f"{task}-{BACKBONES[0]}.csv"))
    assert ((pairs["a_only"] + pairs["b_only"]) <= trials).all()
    assert ((pairs["p_holm"] >= pairs["p"]) & (pairs["p_holm"] <= 1)).all()
    # Each pair's discordant trials are those its two primary heads ended differently, trial by trial.
    won = {}
    for backbone in BACKBONES:
        e = _metrics(reproduced, "evaluate", f"{task}-{backbone}")
        rows = pd.read_csv(reproduced / "reports" / "plots" / "evaluate" / f"{task}-{backbone}.csv")
        column = f"outcome_{e['pick_head']}" if task == "guide_pick" else f"{e['head']}_outcome"
        won[backbone] = (rows[column] == "success").to_numpy()
    for r in pairs.itertuples():
        assert (r.a_only, r.b_only) == ((won[r.a] & ~won[r.b]).sum(), (won[r.b] & ~won[r.a]).sum()), (r.a, r.b)
        assert (r.rate_a, r.rate_b) == (pytest.approx(won[r.a].mean()), pytest.approx(won[r.b].mean()))


def test_each_guide_pick_trial_row_is_the_trial_its_own_seed_draws(reproduced):
    """Trial i of training seed s, on every backbone, starts from the draws of (evaluate.seed, "evaluate",
    "guide_pick", i, s) at the i-th distance of the distances' blocks: the object and bearing of each per-trial row
    are what a fresh scene draws from that generator (so the backbones were compared on the same trials, each where
    it belongs, and each seed's head on trials of its own)."""
    from pickbench.core import seeding
    from pickbench.tasks.guide_pick.world import GuidePickScene, world_settings

    params = config.load(["evaluate", "guide_pick"], reproduced / "params.yaml")
    e = params.evaluate.guide_pick
    distances = [d for d in e.distances for _ in range(e.trials_per_distance)]
    scene = GuidePickScene(world_settings(params.guide_pick))
    try:
        drawn = [{"seed": s, "trial": i, **scene.reset(seeding.rng(params.evaluate.seed, "evaluate", "guide_pick", i, s),
                                                       distance, e.bearing_deg, visuals=False)}
                 for s in SEEDS for i, distance in enumerate(distances)]
    finally:
        scene.close()
    assert len({(d["object"], round(d["bearing_deg"], 3)) for d in drawn}) > 1  # the trials differ
    for backbone in BACKBONES:
        # pandas 3's default parser reads the decimals as written (float_precision, deprecated, is not needed)
        rows = pd.read_csv(reproduced / "reports" / "plots" / "evaluate" / f"guide_pick-{backbone}.csv")
        for column in ("seed", "trial", "distance", "object"):
            assert rows[column].tolist() == [d[column] for d in drawn], (backbone, column)
        assert rows["bearing_deg"].tolist() == [round(d["bearing_deg"], 3) for d in drawn], backbone


def test_the_hard_variant_ran_the_plain_variant_s_trials_and_the_report_compares_them(reproduced):
    plain, hard = (pd.read_csv(reproduced / "reports" / "plots" / "evaluate" / f"{task}-mobilenet_v2.csv")
                   for task in COBOT_TASKS)
    scene = ["seed", "episode", "object_set", "objects"]
    assert plain[scene].equals(hard[scene])  # the same objects in both variants' trials
    variants = pd.read_csv(reproduced / "reports" / "plots" / "report" / "cobot_grasp_variants.csv")
    assert sorted(variants["backbone"]) == sorted(BACKBONES)
    for row in variants.itertuples():
        for task, rate in (("cobot_grasp", row.plain_success_rate), ("cobot_grasp_hard", row.hard_success_rate)):
            assert rate == pytest.approx(_metrics(reproduced, "evaluate", f"{task}-{row.backbone}")["success_rate"])
        assert row.plain_only + row.hard_only <= len(plain) and row.p <= row.p_holm <= 1
    text = (reproduced / "reports" / "README.md").read_text()
    assert "### Both variants: what the harder scenes cost each backbone" in text
    assert "## cobot_grasp_hard: the same task in harder scenes" in text
    assert ("beside up to 4 flat distractor patches, up to 2 solid distractor boxes (9-14 cm wide, too wide to "
            "grasp, 2-5 cm tall, clear of the targets), with depth noise (4 mm sd)") in text  # from the look params
    assert "| cobot_grasp_hard seen / unseen / wide | success | rank |" in text
    boxes = _metrics(reproduced, "demos", "cobot_grasp_hard")["distractors_per_scene"]
    assert sum(boxes.values()) == _metrics(reproduced, "demos", "cobot_grasp_hard")["episodes"]
    assert "Distractor boxes per scene: " in text and "distractors_per_scene" not in _metrics(
        reproduced, "demos", "cobot_grasp")


def test_dvc_plots_show_the_comparison_and_every_stage_s_plots_with_the_fields_they_name(reproduced, env):
    """`dvc plots show` only warns where a plot names a column its file lacks (a renamed CSV column would leave
    an empty plot): no such warning, and each task's comparison plot holds every backbone's success rate."""
    done = subprocess.run(["dvc", "plots", "show", "--json"], cwd=reproduced, env=env, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "could not find provided field" not in done.stderr.lower(), done.stderr[-3000:]
    shown = json.loads(done.stdout)
    assert not shown.get("errors"), shown["errors"]
    plotted = set(shown["data"])
    for task in TASKS:
        values = shown["data"][f"{task} success by backbone"][0]["content"]["data"]["values"]
        assert {v["backbone"] for v in values} == set(BACKBONES)
        assert all(0.0 <= float(v[f"{task}_success_rate"]) <= 1.0 for v in values)
        for backbone in BACKBONES:
            trials = shown["data"][f"reports/plots/evaluate/{task}-{backbone}.csv"][0]["content"]
            assert trials["spec"]["transform"][0]["aggregate"][0]["op"] == "count"  # outcomes counted, not a line
            assert any(p.startswith(f"reports/plots/train/{task}-{backbone}/") for p in plotted)


@EXPERIMENTS
def test_repro_is_then_up_to_date_and_a_head_change_reruns_only_its_branch(experiments, env):
    """A params change through an experiment, as a user would make it."""
    assert "up to date" in run(["dvc", "status"], experiments, env)
    out = run(["dvc", "exp", "run", "-n", "lr-test", "-S", "profile=tiny", "-S", "train.guide_pick.lr=0.002"],
               experiments, env)
    ran = set(re.findall(r"Running stage '([^']+)'", out))
    # check_params checks the changed params first; its unchanged output reruns nothing
    expected = {f"{stage}@guide_pick-{backbone}" for stage in ("train", "evaluate") for backbone in BACKBONES}
    expected |= {"check_params", "report"}
    assert ran == expected, f"unexpected stages ran: {sorted(ran ^ expected)}"
    assert yaml.safe_load((experiments / "params.yaml").read_text())["train"]["guide_pick"]["lr"] == 0.002
    shown = run(["dvc", "exp", "show", "--md", "--no-pager"], experiments, env)
    assert "lr-test" in shown
    # The README's short selection: each pair's success rate, an experiment a row.
    short = run(["dvc", "exp", "show", "--md", "--no-pager", "--drop", ".*", "--keep", r"Experiment|.*\.success_rate$"],
                experiments, env)
    header = [c.strip() for c in short.splitlines()[0].strip("|").split("|")]
    assert header[0] == "Experiment" and len(header) == 1 + len(TASKS) * len(BACKBONES) <= 60, header
    assert "lr-test" in short


@EXPERIMENTS
def test_a_drift_sweep_experiment_reruns_only_the_evaluate_stage_it_names(experiments, env):
    """After the head-change experiment above (its lr kept): one sweep experiment, then the sweeps table."""
    (command,) = sweeps.queue_commands([0.0], ["guide_pick-mobilenet_v2"], [0.5, 1.0, 1.5, 2.0],
                                       ["profile=tiny", "train.guide_pick.lr=0.002"])
    command.remove("--queue")  # run at once, in the workspace: the queue runs the same command in a copy
    out = run(command, experiments, env)
    assert set(re.findall(r"Running stage '([^']+)'", out)) == {"check_params", "evaluate@guide_pick-mobilenet_v2"}
    swept = _metrics(experiments, "evaluate", "guide_pick-mobilenet_v2")
    assert swept["drift_scale"] == 0.0 and list(swept["by_distance"]) == ["0.5", "1.0", "1.5", "2.0"]
    run([sys.executable, "-m", "tools.sweeps", "table"], experiments, env)
    table = pd.read_csv(experiments / "reports" / "sweeps" / "sweeps.csv")
    assert set(zip(table["backbone"], table["drift_scale"])) == {("mobilenet_v2", 0.0)} | {
        (b, 1.0) for b in BACKBONES}  # the other pairs at 1.0 from the head-change experiment
    at = table.set_index(["backbone", "drift_scale"])
    assert re.fullmatch(r"[0-2]/2", at.loc[("mobilenet_v2", 0.0), "2.0 m"])  # a trial per training seed
    assert pd.isna(at.loc[("mobilenet_v2", 1.0), "2.0 m"])  # the head-change experiment did not go to 2.0 m
    text = (experiments / "reports" / "sweeps" / "README.md").read_text()
    assert "| mobilenet_v2 | 0 |" in text and "drift-0" in text
    assert (experiments / "reports" / "sweeps" / "drift.png").read_bytes()[:4] == b"\x89PNG"


@EXPERIMENTS
def test_a_grasp_physics_experiment_reruns_cobot_demos_and_evaluations_but_no_features_or_training(experiments, env):
    """After the experiments above: faster grasps (docs/speed.md measured them) for one evaluation. Its demos
    rerun for their oracle's check and write the same shards, so its features stage does not; no features or
    train stage is left stale, every other cobot demos and evaluate stage is."""
    out = run(["dvc", "exp", "run", "-n", "grasp-test", "-S", "profile=tiny", "-S", "train.guide_pick.lr=0.002",
               "-S", "cobot_grasp_physics.solver_iterations=25", "-S", "cobot_grasp_physics.moves.lift=0.6",
               "evaluate@cobot_grasp-pixels"], experiments, env)
    assert set(re.findall(r"Running stage '([^']+)'", out)) == {"check_params", "demos@cobot_grasp",
                                                                "evaluate@cobot_grasp-pixels"}
    assert yaml.safe_load((experiments / "params.yaml").read_text())["cobot_grasp_physics"]["solver_iterations"] == 25
    stale = set(re.findall(r"^(\S+):$", run(["dvc", "status"], experiments, env), re.M))
    cobot = {f"evaluate@{task}-{backbone}" for task in ("cobot_grasp", "cobot_grasp_hard") for backbone in BACKBONES}
    expected = cobot - {"evaluate@cobot_grasp-pixels"} | {"demos@cobot_grasp_hard"}
    # Also stale: the drift experiment's guide_pick evaluation (its params are conf/'s again) and the report.
    others = {"evaluate@guide_pick-mobilenet_v2", "report"}
    assert others <= stale and stale - others == expected, sorted((stale - others) ^ expected)


@EXPERIMENTS
def test_a_trunk_seed_experiment_draws_other_weights_for_its_pair_alone_and_the_table_reads_both_draws(experiments,
                                                                                                        env):
    """After the experiments above (their params kept): guide_pick-mnasnet1_0 on another draw of random weights.
    Its features, training and trials run again, nothing else; the trunk is another, and the trunk-seed table
    finds both draws, the grasp experiment's (trunk seed 0) and this one."""
    from pickbench.core import store
    from tools import trunk_seeds

    folder = experiments / "data" / "features" / "guide_pick" / "mnasnet1_0"
    before = store.read_manifest(folder)["fingerprint"]
    (command,) = trunk_seeds.queue_commands(["mnasnet1_0"], [1], [
        "profile=tiny", "train.guide_pick.lr=0.002", "cobot_grasp_physics.solver_iterations=25",
        "cobot_grasp_physics.moves.lift=0.6"])
    command.remove("--queue")
    out = run(command, experiments, env)
    assert set(re.findall(r"Running stage '([^']+)'", out)) == {"check_params"} | {
        f"{stage}@guide_pick-mnasnet1_0" for stage in ("features", "train", "evaluate")}
    assert store.read_manifest(folder)["fingerprint"] != before
    run([sys.executable, "-m", "tools.trunk_seeds", "table"], experiments, env)
    table = pd.read_csv(experiments / "reports" / "sweeps" / "trunk_seeds.csv")
    draws = table[table["backbone"] == "mnasnet1_0"]
    assert sorted(draws["trunk_seed"]) == [0, 1] and (draws["weights"] == "random").all()
    assert "grasp-test" in set(draws["experiment"]) and "| mnasnet1_0 | 2 |" in (
        experiments / "reports" / "sweeps" / "trunk_seeds.md").read_text()
