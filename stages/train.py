"""train@<task>-<backbone>: heads on the cached features -> data/models/<task>/<backbone>.pt."""
from pickbench import config, store
from pickbench.learn import imitation
from pickbench.sim.guide_pick import world_settings
from stages._main import run


def main(task: str, backbone: str) -> None:
    if task != "guide_pick":
        raise config.ParamsError(f"training for {task!r} is not built yet; valid tasks here: guide_pick")
    params = config.load(["seed", "guide_pick", "train"])
    features_dir = f"data/features/{task}/{backbone}"
    meta = {k: v for k, v in store.read_manifest(features_dir).items() if k != "shards"}
    checkpoint, metrics = imitation.train(f"data/demos/{task}", features_dir, params.train.guide_pick,
                                          world_settings(params.guide_pick).camera, params.guide_pick.objects,
                                          params.seed, meta)
    history = metrics.pop("history")
    store.save_torch(f"data/models/{task}/{backbone}.pt", checkpoint)
    store.write_json(f"reports/metrics/train/{task}-{backbone}.json", metrics)
    for head, rows in history.items():
        store.write_csv(f"reports/plots/train/{task}-{backbone}-{head}.csv", rows)
    print(f"train {task}-{backbone}: guiding accuracy {metrics['guide_accuracy']:.1%}, "
          f"picking ({metrics['pick_head']}) joint error {metrics['pick_joint_mae_deg']:.2f} deg")


if __name__ == "__main__":
    run(main, "python -m stages.train <task> <backbone>", with_backbone=True)
