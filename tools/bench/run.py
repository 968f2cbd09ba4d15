"""A make bench run: its inputs checked, every part timed, the results recorded."""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np
import torch

from pickbench.core import config, schema, seeding, store
from pickbench.core.errors import DataError, ParamsError
from pickbench.core.machine import cpu_has_bf16
from pickbench.vision import trunk_cache
from pickbench.vision.backbones import REGISTRY, STRIDES, features_trunk
from tools.bench import (LOCK, METRICS, OUT, POOL_BACKBONE, POOL_WORKERS, PROFILE_BACKBONE, REPEATS, SCENE_YAWS,
                         SCENES, SIZE, TABLES)
from tools.bench.pipeline import (last_make_test, lock_outputs_missing, pipeline_entry, pipeline_floor, read_metrics,
                                  run_rates)
from tools.bench.profiles import features_stage_profile, profile_cobot_scene, profile_summary
from tools.bench.rollouts import (cobot_render, cobot_rollout, guide_pick_evaluate_pool, guide_pick_render,
                                  guide_pick_rollout, precision_agreement)
from tools.bench.tables import bench_runs, library_lines, profile_lines, record, run_table, tables
from tools.bench.timing import machine, machine_swing, peak_line, peaks
from tools.bench.training import cobot_training, training_lines
from tools.bench.trunks import features, roofline, trunk_library


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m tools.bench", description=__doc__.split("\n")[0])
    parser.add_argument("backbones", nargs="*", help=f"default: all of {', '.join(schema.CNN_BACKBONES)}")
    parser.add_argument("--repeats", type=int, default=REPEATS, help="timed runs per figure (median, spread)")
    args = parser.parse_args(argv)
    names = args.backbones or list(schema.CNN_BACKBONES)
    for name in names:
        config.check_backbone(name)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    try:  # what the run reads and where its results go: checked before half an hour of timing, not after
        check_inputs()
    except (DataError, ParamsError) as error:
        sys.exit(f"error: {error}")
    # Each pipeline process compiles its trunk for one batch size (the trunk batch for features, 2 for
    # guide_pick's evaluate); without this, the second size would compile a dynamic-shape graph the pipeline
    # never runs.
    torch._dynamo.config.automatic_dynamic_shapes = False
    with tempfile.TemporaryDirectory(prefix="pickbench-bench-trunks-") as folder, \
            mock.patch.dict(os.environ, {trunk_cache.CACHE_ENV: folder}):
        # An empty cache of compiled trunks, as on a fresh machine, whatever this machine's holds.
        return _run(names, args.repeats)


def check_inputs() -> None:
    """Everything a run reads besides the machine, checked at its start: the bench file it adds to, the last
    make test's record, the last repro's metrics and dvc.lock (where there are metrics), and a precision this
    CPU can time."""
    bench_runs(OUT)
    last_make_test("")  # read and checked; its entry is taken at the end, for the machine class timed
    if Path(METRICS).is_dir():
        for stage in ("demos", "features", "train", "evaluate"):
            read_metrics(Path(METRICS) / stage)
        lock_outputs_missing(LOCK)
    precision = config.load(["features"]).features.precision
    if precision == "bf16" and not cpu_has_bf16():
        raise ParamsError("features.precision is bf16, but this CPU has no native bf16 (AVX-512 BF16 or AMX): "
                          "torch would emulate it, minutes a matmul, so neither the trunks nor the bf16 peak they "
                          "are held against can be timed here; bench with features.precision auto (fp32 here) "
                          "or fp32 (`make params OVERRIDES=features.precision=auto`)")


def _time_scenes(out: dict, params, world, scene, names: list[str], repeats: int) -> None:
    """Renders, the evaluate pools, the cobot episodes and their profiles, and the cobot training sessions."""
    from pickbench.tasks.cobot_grasp import demos as cobot_scenes

    jobs = [(params.seed, "bench", i, world.seen) for i in range(SCENES)]
    out["render"] = {"guide_pick": guide_pick_render(scene, repeats)}
    evaluate_pool = guide_pick_evaluate_pool(scene.settings, params, repeats)
    if evaluate_pool is None:
        out["rollout"]["guide_pick_pool_note"] = f"no trained {POOL_BACKBONE} model: run dvc repro first"
    else:
        out["rollout"]["guide_pick_pool"], out["profile"]["guide_pick"] = evaluate_pool
    with cobot_scenes.pool(world, "bench", most=POOL_WORKERS) as workers:
        out["render"]["cobot_grasp"] = cobot_render(world, jobs, workers, repeats)
        # With the grasp physics it ran (cobot_grasp_physics), which sets most of an episode's time.
        out["rollout"]["cobot_grasp"] = cobot_rollout(jobs, workers, repeats) | {
            "grasp_physics": dataclasses.asdict(world.physics)}
        out["profile"]["cobot_grasp"] = profile_summary(
            list(workers.map(profile_cobot_scene, jobs)),
            f"a scene rendered, then rebuilt for each of {len(SCENE_YAWS)} grasps", "scenes")
    for line in profile_lines(out):
        print(line, flush=True)
    # The cobot heads' cost grows with the maps' depth: the shallowest and the deepest of this run's trunks.
    depth = {n: REGISTRY[n].channels[params.features.layer] for n in names}
    depths = {n: depth[n] for n in (min(names, key=depth.get), max(names, key=depth.get))}
    out["train"] = {"cobot_grasp": cobot_training(world, params.train.cobot_grasp, depths,
                                                  world.camera.size // STRIDES[params.features.layer], repeats)}
    print(*training_lines(out), sep="\n", flush=True)
    print(f"render: guide_pick {out['render']['guide_pick']['images_per_second']:.1f} images/s, cobot_grasp "
          f"{out['render']['cobot_grasp']['images_per_second']:.1f} (pool "
          f"{out['render']['cobot_grasp']['pool_images_per_second']:.1f}); cobot_grasp "
          f"{out['rollout']['cobot_grasp']['episodes_per_second']:.2f} episodes/s", flush=True)


def _time_trunk(out: dict, name: str, params, scene, images, repeats: int) -> None:
    """One backbone's figures: its extraction against the anchors, its guide_pick loop, bf16 against fp32
    decisions, its features stage's profile (PROFILE_BACKBONE) and its kept library (compiled trunks)."""
    seed = params.seed
    # Each backbone as a fresh pipeline process would see it. Every trunk compiles the same code
    # (nn.Sequential.forward), and past dynamo's recompile limit (8) further trunks silently run eager:
    # before this reset, every backbone after the third was timed eager under "compiled".
    torch._dynamo.reset()
    # Random weights: speed does not depend on them, and nothing needs the ImageNet files.
    pipeline = features_trunk(name, "random", params.features, seed)
    entry = features(pipeline, params.features, seed, images, repeats)
    out["features"][name] = entry
    out["rollout"]["guide_pick"][name] = guide_pick_rollout(scene, name, params.features, seed, repeats)
    agreement = precision_agreement(name, params)
    if agreement is not None:
        out.setdefault("precision_agreement", {})[name] = agreement
        print(f"{name}: bf16 and fp32 features agree on " + ", ".join(
            f"{k} {v:.1%}" for k, v in agreement.items() if k.endswith(("_motion", "_grasp", "_cell"))) +
            "; outputs moved " + " and ".join(f"{agreement[f'{t}_output_shift']:.3f}"
                                              for t in ("guide_pick", "cobot_grasp")) + " spreads", flush=True)
    print(f"{name}: {entry['images_per_second']:.1f} images/s ({entry['precision']}"
          f"{' compiled' if entry['compiled'] else ''}), {entry['speedup_vs_fp32_eager']:.1f}x fp32 eager "
          f"batch 1, {entry['ratio_vs_best_anchor']:.2f}x the best anchor, {entry['efficiency']:.0%} of "
          f"the {roofline(entry['peak'], entry['precision']):.0f} GFLOP/s peak; "
          + (f"{entry['compile_seconds']:.1f} s to compile; " if entry["compiled"] else "") +
          f"guide_pick loop {out['rollout']['guide_pick'][name]['steps_per_second']:.2f} steps/s", flush=True)
    if name == PROFILE_BACKBONE:
        out["profile"]["features"] = features_stage_profile(pipeline, params.features)
        print(profile_lines({"profile": {"features": out["profile"]["features"]}})[0], flush=True)
    if pipeline.compiled:
        entry["library"] = trunk_library(name, params.features, seed, images, repeats, entry.get("build_seconds"))
        print(*library_lines({"features": {name: entry}}), sep="\n", flush=True)


def _run(names: list[str], repeats: int) -> dict:
    """make bench's figures for the backbones `names` (see main)."""
    from pickbench.tasks.cobot_grasp import world as cobot_grasp
    from pickbench.tasks.guide_pick.world import GuidePickScene, world_settings

    params = config.load(["seed", "features", "guide_pick", "cobot_grasp", "cobot_grasp_physics", "train",
                          "backbones"], backbones=tuple(names))
    images = np.random.default_rng(0).integers(0, 256, (2 * params.features.batch_size, SIZE, SIZE, 3), np.uint8)
    out = {"machine": machine(), "date": time.strftime("%Y-%m-%d"), "repeats": repeats, "features": {},
           "rollout": {"guide_pick": {}}, "profile": {}}
    out["peak"] = peaks(repeats)
    print(peak_line(out), flush=True)
    world = cobot_grasp.world_settings(params.cobot_grasp, physics=params.cobot_grasp_physics)
    scene = GuidePickScene(world_settings(params.guide_pick))
    try:
        scene.reset(seeding.rng(params.seed, "bench", "guide_pick"), 1.0, 10.0)
        _time_scenes(out, params, world, scene, names, repeats)
        for name in names:
            _time_trunk(out, name, params, scene, images, repeats)
    finally:
        scene.close()
    out["swing"] = machine_swing(out["features"])
    pipeline = pipeline_floor(METRICS, *run_rates(out, "median"),
                              spread_rates=(run_rates(out, "fastest"), run_rates(out, "slowest")))
    if pipeline is None:
        out["pipeline_note"] = f"no {METRICS}: run dvc repro first for the pipeline's figures"
    else:
        out["pipeline"], note = pipeline_entry(pipeline, LOCK, out["machine"]["class"])
        if note:
            out["pipeline_note"] = note
    tests = last_make_test(out["machine"]["class"])
    if tests:
        out["tests"] = tests
    runs = record(OUT, out)
    store.atomic_write_bytes(TABLES, tables(runs).encode())
    print(run_table(out))
    print(f"{OUT} ({out['machine']['class']}) and {TABLES} written")
    return out
