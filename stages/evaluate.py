"""evaluate@<task>-<backbone>: trials in pybullet with fresh seeds, judged by physics -> reports/metrics/evaluate/,
the per-trial rows, and the observation strips of a success and a failure (data/strips/)."""
from pickbench import cobot_rollout, config, rollout, store, strips
from pickbench.backbones import Trunk, features_trunk
from pickbench.features import PairEncoder, load_stats
from pickbench.learn import qlearning
from pickbench.sim import cobot_grasp, guide_pick
from stages._main import run


def _trunk(backbone: str, params, checkpoint: dict) -> Trunk:
    """The trunk the features stage used (its params and batch), checked against the one the model was trained
    on: cobot_grasp encodes with it; guide_pick's workers build their own from the same params at batch 2."""
    f = params.features
    trunk = features_trunk(backbone, params.backbones[backbone].weights, f, params.seed)
    if (trunk.fingerprint, trunk.precision, f.layer) != (checkpoint["fingerprint"], checkpoint["precision"],
                                                         checkpoint["layer"]):
        raise store.DataError(f"the {backbone} trunk here ({trunk.weights_used} weights {trunk.fingerprint}, "
                              f"{trunk.precision}, layer {f.layer}) is not the one the model was trained on "
                              f"({checkpoint['weights']} {checkpoint['fingerprint']}, {checkpoint['precision']}, "
                              f"layer {checkpoint['layer']}); rerun features and train")
    return trunk


def main(task: str, backbone: str) -> None:
    params = config.load(["seed", task, "features", "evaluate", "backbones"], backbones=(backbone,))
    checkpoint = store.load_torch(f"data/models/{task}/{backbone}.pt")
    trunk = _trunk(backbone, params, checkpoint)
    stats = load_stats(f"data/features/{task}/{backbone}", trunk.channels)
    name = f"{task}-{backbone}"
    if task == "guide_pick":
        f = params.features
        spec = rollout.PolicySpec(backbone, params.backbones[backbone].weights, f, params.seed, stats, checkpoint)
        settings = params.evaluate.guide_pick
        world = guide_pick.world_settings(params.guide_pick, settings.drift_scale)
        metrics, rows, observed = rollout.evaluate(world, spec, settings, params.evaluate.seed, checkpoint["primary"])
        by = ", ".join(f"{d} m {v['success_rate']:.0%}" for d, v in metrics["by_distance"].items())
    else:
        world = cobot_grasp.task_world(params, task)
        encoder = PairEncoder(trunk, stats, batch_size=params.features.batch_size)
        trained = qlearning.heads_from_checkpoint(checkpoint, world)
        primary = checkpoint["primary"]
        heads = {primary: trained[primary]} | {v: h for v, h in trained.items() if v != primary}
        metrics, rows, observed = cobot_rollout.evaluate(world, encoder, heads, checkpoint, params.evaluate.cobot_grasp,
                                               params.evaluate.seed, primary)
        by = ", ".join(f"{s} {v['success_rate']:.0%}" for s, v in metrics["by_object_set"].items())
    metrics["weights"] = trunk.weights_used
    store.write_metrics(f"reports/metrics/evaluate/{name}.json", metrics)
    store.write_csv(f"reports/plots/evaluate/{name}.csv", rows)
    strips.save(f"data/strips/{task}/{backbone}.npz", observed)
    print(f"evaluate {name}: success {metrics['success_rate']:.1%} of {metrics['trials']} ({by})")


if __name__ == "__main__":
    run(main, "python -m stages.evaluate <task> <backbone>", with_backbone=True)
