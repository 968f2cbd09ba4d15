"""train@<task>-<backbone>: heads on the cached features -> data/models/<task>/<backbone>.pt."""
from pickbench import config, store
from pickbench.learn import imitation, qlearning
from pickbench.sim import cobot_grasp, guide_pick
from stages._main import run


def main(task: str, backbone: str) -> None:
    features_dir = f"data/features/{task}/{backbone}"
    meta = {k: v for k, v in store.read_manifest(features_dir).items() if k != "shards"}
    name = f"{task}-{backbone}"
    if task == "guide_pick":
        params = config.load(["seed", "guide_pick", "train"])
        checkpoint, metrics = imitation.train(f"data/demos/{task}", features_dir, params.train.guide_pick,
                                              guide_pick.world_settings(params.guide_pick).camera,
                                              params.guide_pick.objects, params.seed, meta)
        for head, rows in metrics.pop("history").items():
            store.write_csv(f"reports/plots/train/{name}/{head}.csv", rows)
        summary = (f"guiding accuracy {metrics['guide_accuracy']:.1%}, picking ({metrics['pick_head']}) joint error "
                   f"{metrics['pick_joint_mae_deg']:.2f} deg")
    else:
        params = config.load(["seed", task, "train"])
        checkpoint, metrics = qlearning.train(f"data/demos/{task}", features_dir, cobot_grasp.task_world(params, task),
                                              params.train.cobot_grasp, params.seed, meta)
        for head, rows in metrics.pop("curves").items():
            store.write_csv(f"reports/plots/train/{name}/{head}.csv", rows)
        summary = (f"{metrics['head']} greedy hit rate on held-out scenes {metrics['train_success_rate']:.1%} "
                   f"after {metrics['episodes']} episodes")
    store.save_torch(f"data/models/{task}/{backbone}.pt", checkpoint)
    store.write_metrics(f"reports/metrics/train/{name}.json", metrics)
    print(f"train {name}: {summary}")


if __name__ == "__main__":
    run(main, "python -m stages.train <task> <backbone>", with_backbone=True)
