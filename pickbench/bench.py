"""`make bench`: speed figures of this machine, written to reports/bench.json.

Measured in one run on one machine (speeds are compared only within a run): the CPU, the dense matmul peak in
fp32 and bf16, each backbone's images/s through the pipeline's own extraction path (params.yaml's `features`)
against the plain fp32 eager batch-1 recipe, and the renderer's stereo pairs per second. Warm-up excluded;
the median of several repeats, with the spread.

    python -m pickbench.bench [backbone ...]
"""
from __future__ import annotations

import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

from pickbench import config, store
from pickbench.backbones import Trunk, cpu_has_bf16

REPEATS = 3


def _timed(fn, repeats: int = REPEATS) -> dict:
    fn()  # warm-up (and compilation)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times)}


def machine() -> dict:
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    model = next((line.split(":", 1)[1].strip() for line in flags.splitlines() if line.startswith("model name")),
                 platform.processor())
    return {"cpu": model, "threads": torch.get_num_threads(), "amx": " amx_bf16" in flags,
            "avx512_bf16": " avx512_bf16" in flags, "torch": torch.__version__}


def matmul_peak(dtype: torch.dtype, n: int = 2048) -> float:
    generator = torch.Generator().manual_seed(0)
    a = torch.randn(n, n, generator=generator).to(dtype)
    b = torch.randn(n, n, generator=generator).to(dtype)
    t = _timed(lambda: torch.mm(a, b))
    return 2 * n ** 3 / t["median_s"] / 1e9


def features(name: str, settings, seed: int, images: np.ndarray) -> dict:
    pipeline = Trunk(name, "random", settings.layer, settings.precision, seed, settings.compile)
    fast = _timed(lambda: pipeline(images, settings.batch_size))
    plain = Trunk(name, "random", settings.layer, "fp32", seed, False)
    few = images[:4]
    slow = _timed(lambda: plain(few, 1), repeats=1)
    fast_rate = len(images) / fast["median_s"]
    slow_rate = len(few) / slow["median_s"]
    return {"images_per_second": fast_rate, "spread_s": [fast["min_s"], fast["max_s"]],
            "precision": pipeline.precision, "compiled": pipeline.compiled, "batch_size": settings.batch_size,
            "fp32_eager_images_per_second": slow_rate, "speedup_vs_fp32_eager": fast_rate / slow_rate}


def render(world_settings) -> dict:
    from pickbench import seeding
    from pickbench.sim.guide_pick import GuidePickScene

    scene = GuidePickScene(world_settings)
    try:
        scene.reset(seeding.rng(0, "bench", "guide_pick"), 1.0, 10.0)
        t = _timed(lambda: [scene.observe() for _ in range(10)])
    finally:
        scene.close()
    return {"stereo_pairs_per_second": 10 / t["median_s"], "images_per_second": 20 / t["median_s"]}


def main(argv: list[str]) -> None:
    from pickbench.sim.guide_pick import world_settings

    params = config.load(["seed", "features", "guide_pick"])
    names = argv or list(config.BACKBONES)
    for name in names:
        config.check_backbone(name)
    images = np.random.default_rng(0).integers(0, 256, (2 * params.features.batch_size, 224, 224, 3), np.uint8)
    out = {"machine": machine(), "bf16_native": cpu_has_bf16(),
           "peak": {"fp32_gflops": matmul_peak(torch.float32), "bf16_gflops": matmul_peak(torch.bfloat16)},
           "render": render(world_settings(params.guide_pick)), "features": {}}
    for name in names:
        out["features"][name] = features(name, params.features, params.seed, images)
        f = out["features"][name]
        print(f"{name}: {f['images_per_second']:.1f} images/s ({f['precision']}"
              f"{' compiled' if f['compiled'] else ''}), {f['speedup_vs_fp32_eager']:.1f}x fp32 eager batch 1")
    store.write_json("reports/bench.json", out)
    print(f"render: {out['render']['stereo_pairs_per_second']:.1f} stereo pairs/s; reports/bench.json written")


if __name__ == "__main__":
    main(sys.argv[1:])
