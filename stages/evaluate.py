"""evaluate@<task>-<backbone>: trials in pybullet with fresh seeds, judged by physics, each training seed's heads on
trials of their own -> reports/metrics/evaluate/ (pooled over the seeds, and each seed's), the per-trial rows, and
the observation strips of a success and a failure (data/strips/).

The checks common to every task are here; the task's family runs the trials (pickbench/tasks/<family>/evaluate.py,
found through the task registry).
"""
from pickbench.core import config, store, strips
from pickbench.core.errors import DataError
from pickbench.tasks import stage_module
from pickbench.vision.backbones import Trunk, params_trunk
from pickbench.vision.features import load_stats
from stages._main import run


def _trunk(backbone: str, params, checkpoint: dict) -> Trunk:
    """The trunk the features stage used (its params and batch), checked against the one the model was trained
    on: cobot_grasp encodes with it; guide_pick's workers build their own from the same params at batch 2."""
    f = params.features
    trunk = params_trunk(backbone, params)
    if (trunk.fingerprint, trunk.precision, f.layer) != (checkpoint["fingerprint"], checkpoint["precision"],
                                                         checkpoint["layer"]):
        raise DataError(f"the {backbone} trunk here ({trunk.weights_used} weights {trunk.fingerprint}, "
                        f"{trunk.precision}, layer {f.layer}) is not the one the model was trained on "
                        f"({checkpoint['weights']} {checkpoint['fingerprint']}, {checkpoint['precision']}, "
                        f"layer {checkpoint['layer']}); rerun features and train")
    return trunk


def main(task: str, backbone: str) -> None:
    family = stage_module(task, "evaluate")
    params = config.load(family.stage_sections(task), backbones=(backbone,))
    checkpoints = store.load_seed_checkpoints(f"data/models/{task}/{backbone}")
    first = next(iter(checkpoints.values()))  # every seed's heads were trained on the same features
    trunk = _trunk(backbone, params, first)
    stats = load_stats(f"data/features/{task}/{backbone}", trunk.channels, first["stats_sha256"])
    name = f"{task}-{backbone}"
    metrics, rows, observed, by = family.stage(task, backbone, params, checkpoints, trunk, stats)
    metrics["weights"] = trunk.weights_used
    store.write_metrics(f"reports/metrics/evaluate/{name}.json", metrics)
    store.write_csv(f"reports/plots/evaluate/{name}.csv", rows)
    strips.save(f"data/strips/{task}/{backbone}.npz", observed)
    print(f"evaluate {name}: success {metrics['success_rate']:.1%} of {metrics['trials']} trials of "
          f"{len(checkpoints)} training seeds ({by})")


if __name__ == "__main__":
    run(main, "python -m stages.evaluate <task> <backbone>", args=("task", "backbone"))
