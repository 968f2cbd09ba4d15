"""train@<task>-<backbone>: heads on the cached features, once per training seed -> data/models/<task>/<backbone>/
(seed<s>.pt), the metrics (the mean over the seeds and each seed's) and each seed's learning curves.

The task's family does the work (pickbench/tasks/<family>/train.py, found through the task registry).
"""
import time

from pickbench.core import config, store
from pickbench.core.training import over_seeds
from pickbench.tasks import stage_module
from stages._main import run


def main(task: str, backbone: str) -> None:
    features_dir = f"data/features/{task}/{backbone}"
    meta = {k: v for k, v in store.read_manifest(features_dir).items() if k != "shards"}
    name = f"{task}-{backbone}"
    family = stage_module(task, "train")
    start = time.perf_counter()
    checkpoints, metrics, curves, summary = family.stage(task, features_dir, meta,
                                                         config.load(family.stage_sections(task)))
    for seed, by_head in curves.items():
        for head, rows in by_head.items():
            store.write_csv(f"reports/plots/train/{name}/seed{seed}/{head}.csv", rows)
    store.save_seed_checkpoints(f"data/models/{task}/{backbone}", checkpoints)
    # seconds: the whole stage's training, every seed's (each seed's own is in by_seed)
    store.write_metrics(f"reports/metrics/train/{name}.json",
                        {**over_seeds(metrics), "seconds": time.perf_counter() - start})
    print(f"train {name}: {summary}")


if __name__ == "__main__":
    run(main, "python -m stages.train <task> <backbone>", args=("task", "backbone"))
