"""tools.bench's arithmetic and counting (never its speeds)."""
from __future__ import annotations

import json
import time

import pytest
import torch
from torch import nn

from pickbench.core import machine
from tools import bench, repro
from tools.bench import pipeline, profiles
from tools.bench import run as bench_run
from tools.bench import tables, timing, training, trunks


def test_machine_keys():
    m = timing.machine()
    assert set(m) == {"cpu", "class", "threads", "amx", "avx512_bf16", "torch"}
    assert m["threads"] == torch.get_num_threads()
    assert isinstance(m["amx"], bool) and isinstance(m["avx512_bf16"], bool)
    assert m["class"] in ("amx", "avx512_bf16", "avx512", "avx2", "other")


def test_machine_class_is_the_best_recipe_flag():
    assert machine.machine_class({"avx2", "avx512f", "avx512_bf16", "amx_bf16"}) == "amx"
    assert machine.machine_class({"avx2", "avx512f", "avx512_bf16"}) == "avx512_bf16"
    assert machine.machine_class({"avx2", "avx512f"}) == "avx512"
    assert machine.machine_class({"fma", "avx2"}) == "avx2"
    assert machine.machine_class(set()) == "other"


def _run(machine_class, rate):
    """The least of a run that the bench tables print."""
    feature = {"images_per_second": rate, "precision": "fp32", "batch_size": 8, "gflops_per_image": 1.0, "gflops": rate,
               "efficiency": 0.5, "speedup_vs_fp32_eager": 2.0, "ratio_vs_best_anchor": 1.0,
               "anchors": {"fp32_eager_images_per_second": rate / 2, "fp32_eager_batched_images_per_second": rate,
                           "bf16_eager_batched_images_per_second": None,
                           "fp32_compiled_frozen_images_per_second": rate}}
    render = {"images_per_second": 1.0, "pool_images_per_second": 2.0, "pool_speedup": 2.0}
    return {"machine": {"cpu": f"cpu {machine_class}", "class": machine_class, "threads": 2, "torch": "x"},
            "date": "2026-12-16", "peak": {"fp32_gflops": 2.0, "bf16_gflops": 1.0 if machine_class == "amx" else None}, "features": {"vgg16": feature},
            "render": {"guide_pick": render, "cobot_grasp": render},
            "rollout": {"guide_pick": {"vgg16": {"steps_per_second": 1.0}}, "cobot_grasp": {"episodes_per_second": 1.0}},
            "pipeline_note": "3 of the outputs in dvc.lock are not in this checkout"}


def test_bench_file_keeps_each_machine_class(tmp_path):
    path = tmp_path / "bench.json"
    tables.record(path, _run("amx", 10.0) | {"notes": ["timed eager"]})
    tables.record(path, _run("avx2", 3.0))
    runs = tables.record(path, _run("avx2", 4.0))  # replaces avx2's run only
    assert json.loads(path.read_text()) == runs
    assert sorted(runs) == ["amx", "avx2"]
    assert runs["avx2"]["features"]["vgg16"]["images_per_second"] == 4.0
    assert runs["amx"]["features"]["vgg16"]["images_per_second"] == 10.0
    text = tables.tables(runs)
    assert text.index("## amx: cpu amx") < text.index("## avx2: cpu avx2")
    assert "vgg16" in text and "pipeline: 3 of the outputs in dvc.lock are not in this checkout." in text and "Note: timed eager" in text
    assert "bf16 1 GFLOP/s" in text and "no native bf16" in text  # avx2 has no bf16 peak
    assert "rollout: cobot_grasp 1.00 episodes/s\n" in text  # a run from before the grasp physics was recorded
    physics = {"solver_iterations": 50, "above": 0.8, "down": 0.6, "close": 1.0, "closed_hold": 0.25, "lift": 1.0,
               "lifted_hold": 1.0}
    run = _run("avx2", 3.0)
    run["rollout"]["cobot_grasp"]["grasp_physics"] = physics
    assert ("rollout: cobot_grasp 1.00 episodes/s (grasps at 50 solver iterations, moves of above 0.8, down 0.6, "
            "close 1, closed_hold 0.25, lift 1, lifted_hold 1 s)") in tables.run_table(run)


def test_table_holds_each_trunk_against_its_own_peak():
    run = _run("avx2", 3.0)
    before = tables.run_table(run)  # a run from before the per-trunk peak: no peak to print
    run["features"]["vgg16"]["peak"] = {"fp32_gflops": 171.0, "bf16_gflops": None}
    after = tables.run_table(run)

    def peak_column(table):
        return next(line for line in table.splitlines() if line.startswith("vgg16")).split()[7]

    assert peak_column(before) == "-" and peak_column(after) == "171"


def test_bench_file_of_one_run_is_refused(tmp_path):
    from pickbench.core.errors import DataError

    path = tmp_path / "bench.json"
    path.write_text(json.dumps(_run("amx", 1.0)))  # a single run, not runs keyed by class
    with pytest.raises(DataError, match="keyed by machine class"):
        tables.record(path, _run("avx2", 1.0))
    path.write_text("[]")  # JSON, but not a mapping at all
    with pytest.raises(DataError, match="keyed by machine class"):
        tables.record(path, _run("avx2", 1.0))


def _checkout(tmp_path, root, paper_params):
    """A folder with what check_inputs reads: the params, no bench file yet, no make test's record."""
    import shutil

    shutil.copy(paper_params, tmp_path / "params.yaml")


def test_a_run_checks_what_it_reads_before_timing_anything(tmp_path, root, paper_params, monkeypatch):
    from pathlib import Path

    from pickbench.core.errors import DataError

    _checkout(tmp_path, root, paper_params)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench_run, "_run", lambda *args: pytest.fail("timed before its inputs were checked"))
    bench_run.check_inputs()  # all there: no bench file yet, no metrics
    Path("reports").mkdir()
    Path("reports/bench.json").write_text("[1, 2]")
    with pytest.raises(SystemExit, match="error: reports/bench.json is not a bench file"):
        bench_run.main(["vgg16"])
    Path("reports/bench.json").unlink()
    _write(Path("reports/metrics/demos/guide_pick.json"), {"samples": 1, "seconds": 1.0})
    with pytest.raises(DataError, match="dvc.lock is missing"):  # metrics to set against the lock's outputs
        bench_run.check_inputs()
    Path("dvc.lock").write_text("stages: [unclosed")
    with pytest.raises(DataError, match="dvc.lock is not valid YAML"):
        bench_run.check_inputs()
    Path("dvc.lock").write_text("stages: {}\n")
    Path("reports/metrics/train").mkdir()
    Path("reports/metrics/train/guide_pick-vgg16.json").write_text("{not json")
    with pytest.raises(DataError, match="guide_pick-vgg16.json is not valid JSON"):
        bench_run.check_inputs()
    Path("reports/metrics/train/guide_pick-vgg16.json").unlink()
    Path(bench.TESTS_RUN).parent.mkdir(parents=True)
    Path(bench.TESTS_RUN).write_text("{not json")  # a damaged record of the last make test
    with pytest.raises(DataError, match="make_test.json is not the record of a make test"):
        bench_run.check_inputs()


def test_bf16_features_on_a_cpu_without_native_bf16_are_refused_at_the_start(tmp_path, root, paper_params, monkeypatch):
    from pickbench.core.errors import ParamsError

    _checkout(tmp_path, root, paper_params)
    monkeypatch.chdir(tmp_path)
    params = (tmp_path / "params.yaml").read_text()
    assert "precision: auto" in params
    (tmp_path / "params.yaml").write_text(params.replace("precision: auto", "precision: bf16", 1))
    monkeypatch.setattr(bench_run, "cpu_has_bf16", lambda: False)
    with pytest.raises(ParamsError, match="features.precision is bf16, but this CPU has no native bf16"):
        bench_run.check_inputs()
    monkeypatch.setattr(bench_run, "cpu_has_bf16", lambda: True)
    bench_run.check_inputs()


def test_the_plain_fp32_recipes_run_the_trunk_in_torchs_default_memory_format():
    import numpy as np

    from pickbench.vision.backbones import Trunk

    trunk = Trunk("mobilenet_v2", "random", "stride16", "fp32", 0)  # channels_last, as the pipeline runs it
    plain = trunks.default_format(trunk.module)

    def formats(module):  # is each convolution's weight in the default format (those where formats differ)
        return [m.weight.is_contiguous() for m in module.modules()
                if isinstance(m, nn.Conv2d) and m.weight.shape[1] > 1 and m.weight.shape[2:] != (1, 1)]

    assert formats(plain) and all(formats(plain))
    assert not any(formats(trunk.module))  # the copy leaves the trunk channels_last
    images = np.random.default_rng(0).integers(0, 256, (2, 64, 64, 3), np.uint8)
    x = trunk.preprocess(images)
    assert not x.is_contiguous()  # channels_last: _plain must hand the default-format module a contiguous copy
    seen = []
    handle = plain[0].register_forward_pre_hook(lambda module, args: seen.append(args[0].is_contiguous()))
    maps = trunks._plain(trunk, plain, images, bf16=False, channels_last=False)
    handle.remove()
    assert seen == [True]
    assert torch.allclose(maps, trunk(images), atol=1e-4, rtol=1e-4)  # the same trunk, whatever the format


def test_conv_flops_are_exact():
    # 2 FLOPs per multiply-add: 2 * Cin * Cout * k * k * H_out * W_out (no bias counted).
    conv = nn.Conv2d(3, 8, kernel_size=3, padding=1, bias=False)
    assert trunks.gflops_per_image(conv, size=16) * 1e9 == pytest.approx(2 * 3 * 8 * 3 * 3 * 16 * 16)


def test_rate_median_and_spread():
    r = timing.rate("images_per_second", 10, [2.0, 1.0, 4.0])
    assert r == {"images_per_second": 5.0, "images_per_second_spread": [2.5, 10.0]}


def _rounds(slow_round: float):
    """Three rounds of a trunk and its anchors, the machine `slow_round` times slower in the second: counts per
    call (images; GFLOP for the peaks) and seconds per round."""
    counts = {"images_per_second": 100, "fp32_eager_images_per_second": 10, "fp32_eager_batched_images_per_second": 20,
              "bf16_compiled_frozen_images_per_second": 125, "fp32_gflops": 400.0, "bf16_gflops": 1000.0}
    # Per round, in seconds a call: the pipeline 1 s, fp32 eager 1 s, batched 1 s, compiled 1 s except in round
    # 3 (2 s: the anchor's own blip), the peaks 1 s.
    times = {key: [1.0, slow_round, 1.0] for key in counts}
    times["bf16_compiled_frozen_images_per_second"] = [1.0, slow_round, 2.0]
    return counts, times


def test_derived_figures_are_medians_of_each_rounds_own_ratios():
    counts, times = _rounds(slow_round=3.0)
    bf16 = trunks.derived({"precision": "bf16", "gflops_per_image": 2.0}, counts, times)
    assert bf16["images_per_second"] == 100.0  # the median round
    assert bf16["gflops"] == 200.0
    # Every round's own ratio is 0.2, however slow the round: 200 GFLOP/s of 1000, 66.7 of 333.3, 200 of 1000.
    assert bf16["efficiency"] == pytest.approx(0.2) and bf16["efficiency_spread"] == pytest.approx([0.2, 0.2])
    assert bf16["speedup_vs_fp32_eager"] == pytest.approx(10.0)
    # Rounds: 100/125, 33.3/41.7, and 100/62.5 in the compiled anchor's slow round: median 0.8.
    assert bf16["ratio_vs_best_anchor"] == pytest.approx(0.8)
    assert bf16["ratio_vs_best_anchor_spread"] == pytest.approx([0.8, 1.6])
    assert bf16["anchors"]["bf16_compiled_frozen_images_per_second"] == pytest.approx(125 / 2)  # median 2 s
    assert bf16["peak"]["bf16_gflops"] == pytest.approx(1000.0) and bf16["peak"]["fp32_gflops"] == pytest.approx(400.0)
    assert trunks.derived({"precision": "fp32", "gflops_per_image": 2.0}, counts, times)["efficiency"] == pytest.approx(0.5)
    assert trunks.roofline(bf16["peak"], "bf16") == pytest.approx(1000.0)


def test_rounds_interleave_the_recipes():
    # One call of each recipe a round, in turn: a slow minute falls on a whole round, never on one recipe's
    # every call (as when each was timed to the end before the next).
    calls = []
    recipes = {key: (lambda key=key: calls.append(key)) for key in ("a", "b", "c")}
    times, warm = timing.rounds(recipes, repeats=2)
    timed_calls = calls[sum(len(w) for w in warm.values()):]
    assert timed_calls == ["a", "b", "c", "a", "b", "c"]
    assert all(len(t) == 2 for t in times.values()) and all(len(w) >= 2 for w in warm.values())


def test_pool_speedup_is_the_median_of_each_rounds_own_ratio(monkeypatch):
    # Three rounds of one process (2 images a call) and the pool (4 images a call); the machine 3x slower in
    # round 2, which falls on both: every round's own ratio is 1.8, 1.8 and 1.5 (the pool's own blip).
    times = {"one": [1.0, 3.0, 1.0], "pool": [2 / 1.8, 6 / 1.8, 2 / 1.5]}
    monkeypatch.setattr(timing, "rounds", lambda recipes, repeats: ({k: times[k] for k in recipes}, {}))
    out = timing.pool_speedup(("one", 2, None), ("pool", 4, None), repeats=3)
    assert out["one"] == pytest.approx(2.0) and out["one_spread"] == pytest.approx([2 / 3, 2.0])
    assert out["pool"] == pytest.approx(3.0)  # 4 images in the median 1.33 s
    assert out["pool_speedup"] == pytest.approx(1.8)
    assert out["pool_speedup_spread"] == pytest.approx([1.5, 1.8])


def test_machine_swing_spans_every_trunks_rounds():
    features = {"resnet50": {"precision": "bf16", "peak": {"bf16_gflops_spread": [1200.0, 1500.0]}},
                "vgg16": {"precision": "bf16", "peak": {"bf16_gflops_spread": [1000.0, 1400.0]}},
                "mobilenet_v2": {"precision": "fp32", "peak": {"fp32_gflops_spread": [150.0, 160.0]}}}
    swing = timing.machine_swing(features)
    assert swing == {"bf16_gflops": [1000.0, 1500.0], "fp32_gflops": [150.0, 160.0]}
    run = _run("amx", 3.0) | {"swing": swing}
    run["render"]["cobot_grasp"] = run["render"]["cobot_grasp"] | {"pool_speedup": 1.4, "pool_speedup_spread": [1.3, 1.9]}
    table = tables.run_table(run)
    bf16_line = next(line for line in table.splitlines() if "bf16 matmul peak" in line)
    assert "1000-1500 GFLOP/s" in bf16_line and "(1.50x)" in bf16_line and "cannot be called" in bf16_line
    fp32_line = next(line for line in table.splitlines() if "fp32 matmul peak" in line)
    assert "(1.07x)" in fp32_line and "cannot be called" not in fp32_line  # within SWING_NOTE
    assert "(1.40x, rounds 1.30-1.90x)" in table and "(2.00x)" in table  # guide_pick's: a run without rounds
    assert "swing" not in tables.run_table(_run("avx2", 3.0))  # runs before the swing was recorded


def _write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def test_pipeline_floor(tmp_path):
    m = tmp_path / "metrics"
    _write(m / "demos/guide_pick.json", {"samples": 100, "episodes": 10, "seconds": 60.0})
    _write(m / "demos/cobot_grasp.json", {"samples": 50, "episodes": 50, "seconds": 30.0})
    _write(m / "features/guide_pick-vgg16.json", {"samples": 100, "seconds": 120.0})
    _write(m / "features/cobot_grasp-vgg16.json", {"samples": 50, "seconds": 30.0})
    _write(m / "features/cobot_grasp-resnet50.json", {"samples": 50, "seconds": 30.0})
    _write(m / "train/guide_pick-vgg16.json", {"epoch_seconds": 1.0})  # no "seconds"
    _write(m / "train/cobot_grasp-vgg16.json", {"seconds": 90.0, "seeds": [0, 1, 2]})
    _write(m / "evaluate/guide_pick-vgg16.json", {"trials": 5, "steps_mean": 3.0, "seconds": 60.0})
    _write(m / "evaluate/cobot_grasp-vgg16.json", {"trials": 25, "seconds": 60.0})
    _write(m / "demos/cobot_grasp_hard.json", {"samples": 50, "episodes": 50, "seconds": 30.0})
    _write(m / "features/cobot_grasp_hard-vgg16.json", {"samples": 50, "seconds": 30.0})
    _write(m / "train/cobot_grasp_hard-vgg16.json", {"seconds": 45.0, "seeds": [0, 1, 2]})
    _write(m / "evaluate/cobot_grasp_hard-vgg16.json", {"trials": 25, "seconds": 15.0})
    _write(m / "evaluate/guide_pick-pixels.json", {"trials": 5, "steps_mean": 1.0, "seconds": 20.0})  # the control
    out = pipeline.pipeline_floor(m, {"vgg16": 10.0}, guide_pick_images_per_second=4.0, cobot_images_per_second=2.0)
    assert out["paper_repro_minutes"] == pytest.approx((60 + 30 + 120 + 30 + 30 + 90 + 60 + 60 + 30 + 30 + 45 + 15
                                                        + 20) / 60)
    assert out["missing"] == ["train/guide_pick-vgg16"]
    assert out["unmeasured"] == ["features/cobot_grasp-resnet50"]
    features_s = (2 * 100 + 2 * 50 + 2 * 50) / 10.0  # vgg16's files only
    guide = 2 * 100 + 2 * 5 * (3 + 1) + 2 * 5 * (1 + 1)  # demos pairs, then a pair per step and one at the stop
    cobot = 2 * (50 + 25 + 50 + 25)  # RGB + depth of every demo and evaluation scene, both cobot variants
    assert out["guide_pick_render_images"] == guide and out["cobot_render_images"] == cobot
    assert out["floor_minutes"] == pytest.approx((features_s + guide / 4.0 + cobot / 2.0) / 60)
    assert out["features_images"] == 2 * 100 + 2 * 50 + 2 * 50  # the images the floor counts: vgg16's
    assert "floor_minutes_spread" not in out  # given only with the rounds' rates
    spread = pipeline.pipeline_floor(m, {"vgg16": 10.0}, 4.0, 2.0, spread_rates=(({"vgg16": 20.0}, 8.0, 4.0),
                                                                              ({"vgg16": 5.0}, 2.0, 1.0)))
    assert spread["floor_minutes_spread"] == pytest.approx([out["floor_minutes"] / 2, out["floor_minutes"] * 2])
    assert spread["floor_minutes"] == out["floor_minutes"]
    # A head-only change reruns the train and evaluate stages of the tasks reading it (train.cobot_grasp: both
    # cobot variants); a file without seconds adds nothing.
    assert out["head_change_minutes"] == pytest.approx({"guide_pick": (60 + 20) / 60,
                                                        "cobot_grasp": (90 + 60 + 45 + 15) / 60})
    assert out["cobot_train_seconds"] == {"cobot_grasp-vgg16": 90.0, "cobot_grasp_hard-vgg16": 45.0}  # a session each
    assert out["source"] == "reports/metrics (the last dvc repro)"
    assert out["seeds"] == "mixed"  # guide_pick-vgg16's train file is from before training seeds
    _write(m / "train/guide_pick-vgg16.json", {"epoch_seconds": 1.0, "seeds": [0, 1, 2]})
    assert pipeline.pipeline_floor(m, {"vgg16": 10.0}, 4.0, 2.0)["seeds"] == [0, 1, 2]
    by_stage = {"demos": {"guide_pick": 1.0, "cobot_grasp": 0.5, "cobot_grasp_hard": 0.5},  # the same, by stage and task
                "features": {"guide_pick": 2.0, "cobot_grasp": 1.0, "cobot_grasp_hard": 0.5},
                "train": {"cobot_grasp": 1.5, "cobot_grasp_hard": 0.75},
                "evaluate": {"guide_pick": (60 + 20) / 60, "cobot_grasp": 1.0, "cobot_grasp_hard": 0.25}}
    assert out["stage_minutes"].keys() == by_stage.keys()
    for stage, tasks in by_stage.items():
        assert out["stage_minutes"][stage] == pytest.approx(tasks)
    assert out["stage_minutes_total"] == pytest.approx(sum(sum(tasks.values()) for tasks in by_stage.values()))
    assert out["stage_minutes_total"] == pytest.approx(out["paper_repro_minutes"])  # the same sum, until timed
    # Issue 6's 14 pairs: the CNN trunks on guide_pick and cobot_grasp with those tasks' demos, without
    # cobot_grasp_hard and the pixels control.
    assert out["issue_pairs_repro_minutes"] == pytest.approx((60 + 30 + 120 + 30 + 30 + 90 + 60 + 60) / 60)
    issue_features = (2 * 100 + 2 * 50) / 10.0  # guide_pick-vgg16 and cobot_grasp-vgg16 (resnet50's unmeasured)
    issue_renders = (2 * 100 + 2 * 5 * (3 + 1)) / 4.0 + 2 * (50 + 25) / 2.0
    assert out["issue_pairs_floor_minutes"] == pytest.approx((issue_features + issue_renders) / 60)


def test_a_runs_rates_for_the_floor_are_its_medians_or_its_slowest_or_fastest_rounds():
    run = {"features": {"vgg16": {"images_per_second": 10.0, "images_per_second_spread": [8.0, 11.0]}},
           "render": {"guide_pick": {"pool_images_per_second": 4.0, "pool_images_per_second_spread": [3.0, 5.0]},
                      "cobot_grasp": {"pool_images_per_second": 2.0, "pool_images_per_second_spread": [1.5, 2.5]}}}
    assert pipeline.run_rates(run, "median") == ({"vgg16": 10.0}, 4.0, 2.0)
    assert pipeline.run_rates(run, "slowest") == ({"vgg16": 8.0}, 3.0, 1.5)
    assert pipeline.run_rates(run, "fastest") == ({"vgg16": 11.0}, 5.0, 2.5)


def test_pipeline_floor_without_metrics(tmp_path):
    assert pipeline.pipeline_floor(tmp_path / "none", {}, 1.0, 1.0) is None


def test_stage_times_stand_only_where_every_dvc_lock_output_is_here(tmp_path, monkeypatch):
    import yaml

    from pickbench.core.errors import DataError

    monkeypatch.chdir(tmp_path)  # dvc.lock's paths are relative to the checkout
    lock = tmp_path / "dvc.lock"
    lock.write_text(yaml.safe_dump({"schema": "2.0", "stages": {
        "demos@guide_pick": {"outs": [{"path": "data/demos/guide_pick"}, {"path": "reports/demos.json"}]},
        "report": {"cmd": "python -m stages.report"}}}))  # a stage without outs
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports/demos.json").write_text("{}")
    assert pipeline.lock_outputs_missing(lock) == ["data/demos/guide_pick"]  # a fresh clone: metrics, no data
    whole = {"floor_minutes": 2.0, "unmeasured": [], "paper_repro_minutes": 9.0, "missing": [],
             "stage_minutes": {}, "head_change_minutes": {}}
    floor, note = pipeline.pipeline_entry(whole, lock, "amx")
    assert floor == {"floor_minutes": 2.0, "unmeasured": []}
    assert note.startswith("1 of the outputs in ") and "(data/demos/guide_pick among them)" in note
    (tmp_path / "data/demos/guide_pick").mkdir(parents=True)
    assert pipeline.lock_outputs_missing(lock) == []
    # the repro ran here: its stage times stand, summed, where no timed make repro left this lock
    stage_sum, note = pipeline.pipeline_entry(whole, lock, "amx", runs=[])
    assert stage_sum == whole | {"paper_repro_source": "the stages' own seconds summed"}
    assert note.startswith("no `make repro` on this machine class that started from nothing left this")
    lock.write_text("stages: [")
    with pytest.raises(DataError, match="dvc.lock is not valid YAML"):
        pipeline.lock_outputs_missing(lock)
    lock.unlink()
    with pytest.raises(DataError, match="dvc.lock is missing"):
        pipeline.lock_outputs_missing(lock)


def _call(seconds, before, after, returncode=0, empty=False, args=(), profile="paper", machine_class="amx"):
    """A make repro call's record as tools/repro.py writes it: the dvc.lock it found and left."""
    return {"id": f"{seconds}", "start": f"start of a {seconds} s call", "seconds": seconds, "returncode": returncode,
            "args": list(args), "class": machine_class, "profile": profile, "data_empty": empty,
            "dvc_cache_empty": empty, "trunk_cache_empty": empty, "lock_before": before, "lock": after}


def test_a_timed_repro_is_the_calls_from_the_last_start_from_nothing_to_the_whole_pipeline_s_end():
    # an older repro, then one from nothing again: a first call with targets, a second that a session's end
    # killed (counted up to its last heartbeat), a third, a fourth of the whole pipeline; then one with nothing
    # left to run
    runs = [_call(50.0, None, "old", empty=True), _call(900.0, "old", "a", empty=True, args=["features@*"]),
            _call(600.0, "a", "b", returncode=None), _call(240.0, "c", "d", args=["evaluate@*"]),
            _call(60.0, "d", "new", args=["-f"]), _call(5.0, "new", "new")]
    timed = repro.timed_repro(runs, "new")
    assert timed == {"minutes": 30.0, "calls": 4, "start": "start of a 900.0 s call", "profile": "paper",
                     "class": "amx", "trunk_cache_empty": True}
    assert repro.timed_repro(runs, "old") is None  # dvc.lock is no longer the one the repro left
    assert repro.timed_repro(runs + [_call(30.0, "new", "newer")], "newer") is None  # a rerun after the repro
    assert repro.timed_repro(runs[:3] + [_call(240.0, "x", "d")] + runs[4:], "new") is None  # dvc repro between
    assert repro.timed_repro(runs[:4] + [_call(60.0, "d", "new", returncode=1)], "new") is None  # it failed
    assert repro.timed_repro(runs[:4] + [_call(60.0, "d", "new", args=["report"])], "new") is None  # a target
    assert repro.timed_repro(runs[:4] + [_call(60.0, "d", "new", profile="tiny")], "new") is None  # two profiles
    assert repro.timed_repro(runs[2:], "new") is None  # no call started from nothing
    assert repro.timed_repro([], None) is None


def test_a_timed_repro_sets_paper_repro_minutes_to_its_wall_time(tmp_path, monkeypatch):
    import yaml

    monkeypatch.chdir(tmp_path)
    lock = tmp_path / "dvc.lock"
    lock.write_text(yaml.safe_dump({"schema": "2.0", "stages": {"report": {"cmd": "python -m stages.report"}}}))
    whole = {"floor_minutes": 2.0, "paper_repro_minutes": 9.0, "stage_minutes_total": 9.0, "missing": []}
    runs = [_call(360.0, None, "a", empty=True, args=["demos@*"]), _call(240.0, "a", repro.lock_md5(lock))]
    entry, note = pipeline.pipeline_entry(whole, lock, "amx", runs)
    assert note is None and entry["paper_repro_minutes"] == 10.0 and entry["wall_over_stage_sum"] == 10.0 / 9.0
    assert entry["paper_repro_source"] == "make repro's wall time (2 calls from start of a 360.0 s call, paper profile)"
    row = tables.goal_cells(_run("amx", 3.0) | {"pipeline": entry})
    assert "met: 10.0 min, make repro's wall time, 2 calls; wall not met: 1.11x the stage sum" in row
    other, note = pipeline.pipeline_entry(whole, lock, "avx2", runs)  # timed on another machine class
    assert other["paper_repro_minutes"] == 9.0 and note.startswith("no `make repro` on this machine class")


def test_table_prints_the_floor_alone_where_the_stage_times_are_another_machines():
    floor = {"floor_minutes": 12.5, "floor_features_minutes": 10.0, "floor_render_minutes": 2.5, "unmeasured": []}
    repro = {"paper_repro_minutes": 40.0, "missing": [], "head_change_minutes": {"guide_pick": 3.0},
             "stage_minutes": {"demos": {"guide_pick": 1.0}}}
    alone = tables.run_table(_run("avx2", 3.0) | {"pipeline": floor})
    assert "pipeline: floor at these rates 12.5 min (features 10.0 + renders 2.5; not benchmarked: none)" in alone
    assert "last repro" not in alone and "head-only" not in alone and "by stage" not in alone
    both = tables.run_table(_run("amx", 3.0) | {"pipeline": floor | repro})
    assert "pipeline: last repro 40.0 min, floor at these rates 12.5 min (features 10.0 + renders 2.5; missing " \
           "seconds: none; not benchmarked: none)" in both
    assert "head-only change reruns: train.guide_pick 3.0 min" in both and "demos 1.0 (guide_pick 1.0)" in both
    assert "cobot_grasp training" not in both  # a run from before the bench recorded it
    trained = tables.run_table(_run("amx", 3.0) | {"pipeline": floor | repro | {"cobot_train_seconds": {"x-a": 80.0,
                                                                                                  "x-b": 95.0}}})
    assert "cobot_grasp training: 80-95 s (highest x-b) a backbone (its head variants side by side)" in trained


def test_reports_bench_md_is_the_one_make_bench_writes_from_the_committed_bench_file(root):
    from pickbench.core import store

    assert (root / bench.TABLES).read_text() == tables.tables(store.read_json(root / bench.OUT)), \
        "reports/bench.md differs from reports/bench.json: rerun make bench, or write it with tables.tables"


def test_tables_list_the_backbones_in_params_order():
    run = _run("avx2", 3.0)
    run["features"] = {"mnasnet1_0": run["features"]["vgg16"], "vgg16": run["features"]["vgg16"]}
    run["rollout"]["guide_pick"]["mnasnet1_0"] = run["rollout"]["guide_pick"]["vgg16"]
    rows = [row.split()[0] for row in tables.run_table(run).splitlines()]
    assert rows.index("vgg16") < rows.index("mnasnet1_0")  # guide_pick's paper's trunks first, not by name


def test_the_goals_table_holds_each_class_to_each_goal():
    slow, fast = _run("amx", 10.0), _run("avx2", 3.0)
    fast["features"]["vgg16"] |= {"efficiency": 0.9, "ratio_vs_best_anchor": 1.2}
    slow["features"]["resnet50"] = slow["features"]["vgg16"] | {"ratio_vs_best_anchor": 0.8,
                                                                "speedup_vs_fp32_eager": 4.0}
    slow["swing"] = {"bf16_gflops": [100.0, 300.0]}
    fast["swing"] = {"fp32_gflops": [100.0, 110.0]}
    slow["render"] = {"guide_pick": {"pool_speedup": 1.9}, "cobot_grasp": {"pool_speedup": 1.7}}
    slow["pipeline"] = {"floor_minutes": 20.0, "paper_repro_minutes": 40.0, "cobot_train_seconds": {"a": 50.0, "b": 70.0},
                        "head_change_minutes": {"guide_pick": 1.5, "cobot_grasp": 3.0}}
    fast["pipeline"] = {"floor_minutes": 20.0, "paper_repro_minutes": 25.0, "cobot_train_seconds": {"a": 50.0},
                        "head_change_minutes": {"guide_pick": 1.5}}
    rows = {row.split(" | ")[0][2:]: row.split(" | ")[1:] for row in tables.goals_table({"avx2": fast, "amx": slow})
            .splitlines()[2:]}
    row = {goal.split("`")[1] if "`" in goal else goal.split(" ")[0]: cells for goal, cells in rows.items()}

    def goals(run):  # {goal key: the run's cell}, the run alone in the table
        lines = tables.goals_table({"amx": run}).splitlines()[2:]
        return {line.split(" | ")[0].split("`")[1]: line.split(" | ")[1].removesuffix(" |") for line in lines
                if "`" in line.split(" | ")[0]}
    assert rows["machine, date"] == ["cpu amx, 2026-12-16", "cpu avx2, 2026-12-16 |"]  # classes by name
    assert row["the"] == ["3.00x (bf16), past 1.2x", "1.10x (fp32) |"]
    assert row["ratio_vs_best_anchor"] == ["not met: 0.80-1.00x (lowest resnet50)", "met: 1.20-1.20x (lowest vgg16) |"]
    assert row["efficiency"] == ["not met: resnet50 50.0%, vgg16 50.0%", "met: vgg16 90.0% |"]
    assert row["speedup_vs_fp32_eager"] == ["not met: 4.0x", "- |"]  # a goal on AMX only; no resnet50 in avx2's run
    assert row["pool_speedup"] == ["not met: render guide_pick 1.90x, render cobot_grasp 1.70x",
                                   "met: render guide_pick 2.00x, render cobot_grasp 2.00x |"]
    repro, to_floor = [cells for goal, cells in rows.items() if goal.startswith("`paper_repro_minutes`")]
    assert repro == ["not met: 40.0 min", "25.0 min (not a goal on this class) |"]
    assert to_floor == ["not met: 2.00x (floor 20.0 min)", "met: 1.25x (floor 20.0 min) |"]
    # Runs since 2026-12-24 also give the issue's 14 pairs (the CNN trunks on the papers' tasks) on their own.
    slow["pipeline"] |= {"issue_pairs_repro_minutes": 28.0, "issue_pairs_floor_minutes": 16.0}
    fast["pipeline"] |= {"issue_pairs_repro_minutes": 22.0, "issue_pairs_floor_minutes": 16.0}
    issue_rows = {row.split(" | ")[0][2:]: row.split(" | ")[1:]
                  for row in tables.goals_table({"avx2": fast, "amx": slow}).splitlines()[2:]}
    repro, to_floor = [cells for goal, cells in issue_rows.items() if goal.startswith("`paper_repro_minutes`")]
    assert repro == ["not met: 40.0 min; the issue's 14 pairs met: 28.0 min",
                     "25.0 min (not a goal on this class); the issue's 14 pairs 22.0 min |"]
    assert to_floor == ["not met: 2.00x (floor 20.0 min); the issue's 14 pairs not met: 1.75x (floor 16.0 min)",
                        "met: 1.25x (floor 20.0 min); the issue's 14 pairs not met: 1.38x (floor 16.0 min) |"]
    without_repro = {k: v for k, v in fast["pipeline"].items() if k in ("floor_minutes", "issue_pairs_floor_minutes")}
    assert tables.goals_table({"avx2": fast | {"pipeline": without_repro}}).splitlines()[-4] == (
        "| `paper_repro_minutes` at most 1.3x `floor_minutes` | - (floor 20.0 min; the issue's 14 pairs' floor "
        "16.0 min) |")
    assert "pipeline, the issue's 14 pairs (the seven CNN trunks on guide_pick and cobot_grasp, with their demos): " \
           "last repro 28.0 min, floor 16.0 min" in tables.run_table(
        _run("amx", 3.0) | {"pipeline": slow["pipeline"] | {"unmeasured": []}})
    assert row["head_change_minutes"] == ["not met: train.guide_pick 1.5 min, train.cobot_grasp 3.0 min",
                                          "met: train.guide_pick 1.5 min |"]
    assert row["cobot_train_seconds"] == ["not met: 50-70 s (highest b)", "met: 50-50 s (highest a) |"]
    # The bench's timed training sessions stand beside the repro's stage times, or alone where those are missing.
    sessions = [{"backbone": b, "precision": p, "stage_seconds": t}
                for b, p, t in (("a", "fp32", 90.0), ("a", "bf16", 40.0), ("b", "fp32", 120.0), ("b", "bf16", 55.0))]
    slow["train"] = {"cobot_grasp": {"runs": sessions}}
    assert goals(slow)["cobot_train_seconds"] == ("not met: 50-70 s (highest b) (this run's timed sessions: fp32 "
                                                  "90-120 s (highest b), bf16 autocast "
                                                  "40-55 s (highest b))")
    del slow["pipeline"]["cobot_train_seconds"]
    assert goals(slow)["cobot_train_seconds"].startswith("- (this run's timed sessions: fp32 90-120 s")
    del fast["pipeline"]  # a run without the repro's figures: each says it lacks them
    assert tables.goals_table({"avx2": fast}).splitlines()[-4:] == [
        "| `paper_repro_minutes` at most 1.3x `floor_minutes` | - (no floor) |",
        "| `head_change_minutes` at most 2 | - |", "| `cobot_train_seconds` at most 60 a backbone | - |",
        "| `make test` at most 12 minutes | - |"]  # no whole make test recorded before this run
    fast["tests"] = {"minutes": 12.5, "tests": 275, "date": "2026-12-24"}
    assert goals(fast)["make test"] == "not met: 12.5 min, 275 tests, 2026-12-24"


def test_warm_up_runs_until_calls_stop_getting_faster(monkeypatch):
    from types import SimpleNamespace

    # A clock that says each call's length (start, end pairs): 0.2 s, then 0.02 twice, then calls never made.
    ticks = iter([0.0, 0.2, 0.2, 0.22, 0.22, 0.24, 0.24, 0.25, 0.25, 0.26])
    monkeypatch.setattr(timing, "time", SimpleNamespace(perf_counter=lambda: next(ticks)))
    assert timing.warm_up(lambda: None) == pytest.approx([0.2, 0.02, 0.02])  # the third is not clearly faster
    ticks = iter([0.0, 1.0, 1.0, 1.5, 1.5, 1.75, 1.75, 1.85, 1.85, 1.9, 1.9, 1.92])
    assert timing.warm_up(lambda: None) == pytest.approx([1.0, 0.5, 0.25, 0.1, 0.05])  # at most 5


def test_profile_parts_sort_pybullet_calls_the_trunk_and_the_rest():
    """A real workload under cProfile: physics steps and a render in a pybullet client, a trunk's pass, Python."""
    import numpy as np
    import pybullet as p

    from pickbench.vision.backbones import Trunk

    trunk = Trunk("pixels", "auto", "stride16", "fp32", seed=0)
    images = np.zeros((2, 224, 224, 3), np.uint8)
    client = p.connect(p.DIRECT)
    try:
        def work():
            for _ in range(100):
                p.stepSimulation(physicsClientId=client)
            p.getCameraImage(32, 32, physicsClientId=client)
            p.getNumBodies(physicsClientId=client)
            trunk(images)
            sum(i * i for i in range(200_000))  # Python's own time

        parts = profiles.profile_parts(work)
    finally:
        p.disconnect(client)
    for part in ("physics", "rendering", "pybullet_other", "trunk", "rest"):
        assert parts[part] > 0, part
    assert parts["loading"] == parts["kinematics"] == 0.0
    assert sum(v for k, v in parts.items() if k != "seconds") == pytest.approx(parts["seconds"])


def test_a_profiled_cobot_scene_is_rendered_and_grasped_in_physics(paper_params):
    from pickbench.core import config
    from pickbench.tasks.cobot_grasp import demos as cobot_scenes
    from pickbench.tasks.cobot_grasp import world as cobot_grasp

    params = config.load(["cobot_grasp", "cobot_grasp_physics"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp, physics=params.cobot_grasp_physics)
    cobot_scenes._init_worker(world)
    try:
        runs = [profiles.profile_cobot_scene((0, "bench", i, world.seen)) for i in range(2)]
    finally:
        cobot_scenes._scene.close()
        cobot_scenes._scene = None
    summary = profiles.profile_summary(runs, "a scene", "scenes")
    assert summary["scenes"] == 2 and summary["seconds_per_run"] == pytest.approx(sum(r["seconds"] for r in runs) / 2)
    shares = summary["shares"]
    assert shares["physics"] > 0 and shares["loading"] > 0 and shares["rendering"] > 0 and shares["trunk"] == 0.0
    assert sum(shares.values()) == pytest.approx(1.0)
    table = tables.run_table(_run("avx2", 3.0) | {"profile": {"cobot_grasp": summary}})
    shown = next(row for row in table.splitlines() if row.startswith("time: cobot_grasp evaluate, in a pool worker, a scene: "))
    named = [part.rsplit(" ", 1)[0] for part in shown.split("(", 1)[1].rstrip(")").split(", ")]
    assert named == sorted(named, key=lambda part: -shares[part]) and "trunk" not in named


def test_a_timed_cobot_scene_is_grasped_once_per_head_of_the_evaluation(paper_params):
    import math

    import numpy as np

    from pickbench.core import config

    heads = config.load(["train"], paper_params).train.cobot_grasp.heads
    grasps = profiles.scene_grasps({"centres": np.array([[0.41, -0.05, 0.02], [0.5, 0.1, 0.02]])})
    assert len(grasps) == len(heads)  # cobot_rollout's episodes/s and the profile: an evaluation scene's grasps
    assert all((x, y) == (0.41, -0.05) for x, y, _ in grasps)  # at its first object's centre
    assert [yaw for _, _, yaw in grasps] == pytest.approx([math.radians(d) for d in bench.SCENE_YAWS])


def test_a_profiled_features_stage_runs_the_stages_own_extraction(paper_params):
    import dataclasses

    from pickbench.core import config

    settings = dataclasses.replace(config.load(["features"], paper_params).features, compile=False)
    from pickbench.vision.backbones import features_trunk

    summary = profiles.features_stage_profile(features_trunk("mobilenet_v2", "random", settings, 0), settings, pairs=8)
    shares = summary["shares"]
    assert summary["stages"] == 1 and summary["what"] == "mobilenet_v2, 8 random image pairs in one shard"
    assert shares["trunk"] > 0 and shares["rest"] > 0 and shares["physics"] == shares["rendering"] == 0.0
    assert sum(shares.values()) == pytest.approx(1.0)
    # In a run's own order (guide_pick's pool, cobot's, then the trunks) and in reports/bench.json's (by name),
    # the same lines: the features stage first, then the evaluations by task.
    for profile in ({"guide_pick": summary, "cobot_grasp": summary, "features": summary},
                    {"cobot_grasp": summary, "features": summary, "guide_pick": summary}):
        lines = tables.profile_lines({"profile": profile})
        assert [line.split(", ")[0] for line in lines] == \
               ["time: features stage", "time: cobot_grasp evaluate", "time: guide_pick evaluate"]


def test_a_trunk_library_is_timed_against_torch_compile_as_the_features_stage_and_evaluate_run_it(monkeypatch):
    from types import SimpleNamespace

    import numpy as np

    from pickbench.vision import trunk_cache
    from pickbench.vision.backbones import features_trunk

    build = trunk_cache.build

    settings = SimpleNamespace(layer="stride16", precision="fp32", compile=True, trunk_batch=0, device="cpu")
    images = np.random.default_rng(0).integers(0, 256, (4, 64, 64, 3), np.uint8)
    threads = torch.get_num_threads()
    out = trunks.trunk_library("mnasnet1_0", settings, 0, images, repeats=1)
    assert torch.get_num_threads() == threads  # the evaluate setting's one thread is undone
    assert list(out) == ["features", "evaluate"]
    assert (out["features"]["threads"], out["evaluate"]["threads"]) == (threads, 1)
    assert out["features"]["batch_size"] == out["evaluate"]["batch_size"] == 2  # fp32's trunk batch; evaluate's
    for setting in out.values():
        assert setting["identical"] is True
        assert setting["load_seconds"] > 0 and setting["build_seconds"] > 0
        assert setting["compiled_images_per_second"] > 0 and setting["library_images_per_second"] > 0
        assert setting["ratio_vs_compiled"] == pytest.approx(
            setting["library_images_per_second"] / setting["compiled_images_per_second"])  # one round
    [line] = tables.library_lines({"features": {"mnasnet1_0": {"library": out}, "vgg16": {}}})
    assert line.startswith("library: mnasnet1_0 features (batch 2, ") and "; evaluate (batch 2, 1 thread) built in" in line
    assert "MAPS DIFFER" not in line
    out["evaluate"]["identical"] = False
    assert tables.library_lines({"features": {"mnasnet1_0": {"library": out}}})[0].endswith("MAPS DIFFER")
    # make bench's features() builds the features setting's library into the run's cache (here the test session's)
    # and times it: that one is loaded from there, not built again; the evaluate setting's is built.
    trunk = features_trunk("mnasnet1_0", "random", settings, 0)
    trunk.library(trunk.preprocess(images[:trunk.batch]))
    builds = []
    monkeypatch.setattr(trunk_cache, "build", lambda *args: builds.append(torch.get_num_threads()) or build(*args))
    again = trunks.trunk_library("mnasnet1_0", settings, 0, images, repeats=1, features_build_seconds=12.5)
    assert again["features"]["build_seconds"] == 12.5 and again["evaluate"]["build_seconds"] > 0
    assert builds == [1]  # the evaluate setting's, on one thread
    assert all(setting["identical"] for setting in again.values())


def test_cobot_training_times_the_stages_own_sessions_in_each_precision(paper_params, monkeypatch):
    """Every head variant of train.cobot_grasp, at each map depth, runs qlearning.run_session's two sessions of
    TRAIN_EPISODES on maps of the features' shape, one thread; in bf16 (train.cobot_grasp.precision) its training
    forwards run the head's convolutions in bf16 under autocast, and its held-out accuracy checks in float32."""
    from pickbench.core import config
    from pickbench.tasks.cobot_grasp import train as qlearning
    from pickbench.tasks.cobot_grasp import world as cobot_grasp

    params = config.load(["cobot_grasp", "train"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp)
    ran, real = [], qlearning.run_session

    def counted(head, session, maps, rewards, val_maps, val_rewards, s, rng, desc):
        convs = set()
        hook = head.body[0].register_forward_hook(
            lambda module, args, out: convs.add((torch.is_autocast_enabled("cpu"), out.dtype)))
        try:
            result = real(head, session, maps, rewards, val_maps, val_rewards, s, rng, desc)
        finally:
            hook.remove()
        episodes = s.session1_episodes if session == 1 else s.session2_episodes
        ran.append((desc, session, episodes, tuple(maps.shape[1:]), frozenset(convs), torch.get_num_threads()))
        return result

    monkeypatch.setattr(qlearning, "run_session", counted)
    monkeypatch.setattr(training, "TRAIN_EPISODES", 2)
    monkeypatch.setattr(training, "TRAIN_SCENES", 4)
    monkeypatch.setattr(training, "cpu_has_bf16", lambda: True)  # both precisions, whatever this CPU has
    threads = torch.get_num_threads()
    torch.set_num_threads(3)  # so that the sessions' one thread is a change
    try:
        out = training.cobot_training(world, params.train.cobot_grasp, {"shallow": 4, "deep": 8}, 14, repeats=2)
        assert torch.get_num_threads() == 3  # put back
    finally:
        torch.set_num_threads(threads)
    heads = params.train.cobot_grasp.heads
    fp32 = frozenset({(False, torch.float32)})
    bf16 = fp32 | {(True, torch.bfloat16)}
    assert {(d, k, c, convs) for d, k, _, (c, *_), convs, _ in ran} == {
        (v, k, 2 * depth, convs) for v in heads for k in (1, 2) for depth in (4, 8) for convs in (fp32, bf16)}
    assert all(episodes == 2 and shape[1:] == (14, 14) and one == 1 for _, _, episodes, shape, _, one in ran)
    assert len(ran) >= 24 * (2 + 2)  # each after at least two warm-up calls
    assert [(r["backbone"], r["channels"], r["precision"]) for r in out["runs"]] == [
        ("shallow", 4, "fp32"), ("shallow", 4, "bf16"), ("deep", 8, "fp32"), ("deep", 8, "bf16")]
    assert all(list(r["heads"]) == list(heads) and r["stage_seconds"] > 0 for r in out["runs"])
    assert out["episodes"] == {"session1": params.train.cobot_grasp.session1_episodes,
                               "session2": params.train.cobot_grasp.session2_episodes}


def test_cobot_training_scales_each_round_to_the_stage_as_its_workers_share_the_heads(paper_params, monkeypatch):
    """A stage's seconds: each variant's episodes at that round's cost an episode, the variants handed in order
    to the next free worker (qlearning.train's pool)."""
    from dataclasses import replace

    from pickbench.core import config
    from pickbench.core.pool import WORKERS_ENV
    from pickbench.tasks.cobot_grasp import world as cobot_grasp

    params = config.load(["cobot_grasp", "train"], paper_params)
    world = cobot_grasp.world_settings(params.cobot_grasp)
    # Seconds an episode (session 1, session 2) of the three variants; round 2 runs twice as slow.
    cost = {"projection-rotation": (0.01, 0.04), "projection-fixed": (0.005, 0.02), "paper-fixed": (0.002, 0.008)}

    def rounds(recipes, repeats):
        return {key: [f * cost[key[1]][key[3] - 1] * training.TRAIN_EPISODES for f in (1, 2)] for key in recipes}, {}

    monkeypatch.setattr(training, "rounds", rounds)
    settings = replace(params.train.cobot_grasp, heads=list(cost), session1_episodes=1000, session2_episodes=1500)
    # 70, 35 and 14 s: the first on one worker, the other two on the other (49 s); one worker runs all three.
    for workers, seconds in ((2, 70.0), (1, 119.0), (3, 70.0)):
        monkeypatch.setenv(WORKERS_ENV, str(workers))
        out = training.cobot_training(world, settings, {"a": 4}, 14, repeats=2)
        run = next(r for r in out["runs"] if r["precision"] == "fp32")
        assert run["stage_seconds_spread"] == pytest.approx([seconds, 2 * seconds])
        assert run["heads"]["projection-rotation"] == pytest.approx({"session1_ms": 15.0, "session2_ms": 60.0})
    # Handed out in order, not longest first: the shortest two first, then the longest beside the shortest.
    monkeypatch.setenv(WORKERS_ENV, "2")
    out = training.cobot_training(world, replace(settings, heads=list(cost)[::-1]), {"a": 4}, 14, repeats=2)
    assert next(r for r in out["runs"] if r["precision"] == "fp32")["stage_seconds_spread"] == pytest.approx([84.0, 168.0])
    out = training.cobot_training(world, settings, {"a": 4}, 14, repeats=2)
    line = training.training_lines({"train": {"cobot_grasp": out}})[0]
    assert line.startswith("training: cobot_grasp in fp32, ") and "a (4 channels) 105 s a stage (" in line


def test_make_bench_takes_the_last_whole_make_test_of_this_machine_class(tmp_path):
    from pickbench.core import machine
    from pickbench.core.errors import DataError
    from tools.bench.pipeline import last_make_test, write_make_test

    record = tmp_path / "make_test.json"
    assert last_make_test("avx2", record) is None  # no whole make test has passed here
    write_make_test(record, 11.734, 275)
    here = machine.machine_class(machine.cpu()[1])
    assert last_make_test(here, record) == {"minutes": 11.73, "tests": 275, "date": time.strftime("%Y-%m-%d")}
    assert last_make_test("another class", record) is None  # a checkout copied from another machine
    record.write_text('{"minutes": 11.7}')
    with pytest.raises(DataError, match="not the record of a make test .* run make test again"):
        last_make_test(here, record)
