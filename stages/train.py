"""train@<task>-<backbone>: heads on the cached features -> data/models/<task>/<backbone>.pt, the metrics and
the learning curves.

The task's family does the work (pickbench/tasks/<family>/train.py, found through the task registry).
"""
from pickbench.core import config, store
from pickbench.tasks import stage_module
from stages._main import run


def main(task: str, backbone: str) -> None:
    features_dir = f"data/features/{task}/{backbone}"
    meta = {k: v for k, v in store.read_manifest(features_dir).items() if k != "shards"}
    name = f"{task}-{backbone}"
    family = stage_module(task, "train")
    checkpoint, metrics, curves, summary = family.stage(task, features_dir, meta,
                                                        config.load(family.stage_sections(task)))
    for head, rows in curves.items():
        store.write_csv(f"reports/plots/train/{name}/{head}.csv", rows)
    store.save_torch(f"data/models/{task}/{backbone}.pt", checkpoint)
    store.write_metrics(f"reports/metrics/train/{name}.json", metrics)
    print(f"train {name}: {summary}")


if __name__ == "__main__":
    run(main, "python -m stages.train <task> <backbone>", args=("task", "backbone"))
