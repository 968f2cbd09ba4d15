"""evaluate@<task>-<backbone>: closed-loop trials in pybullet with fresh seeds -> reports/metrics/evaluate/."""
from pickbench import config, rollout, store
from pickbench.backbones import Trunk
from pickbench.features import StereoEncoder, load_stats
from pickbench.policy import GuidePickPolicy
from pickbench.sim import xarm
from pickbench.sim.guide_pick import world_settings
from pickbench.sim.mobile import ARM_MOUNT
from stages._main import run


def main(task: str, backbone: str) -> None:
    if task != "guide_pick":
        raise config.ParamsError(f"evaluation for {task!r} is not built yet; valid tasks here: guide_pick")
    params = config.load(["seed", "guide_pick", "features", "evaluate", "backbones"], backbones=(backbone,))
    f = params.features
    checkpoint = store.load_torch(f"data/models/{task}/{backbone}.pt")
    trunk = Trunk(backbone, params.backbones[backbone].weights, f.layer, f.precision, params.seed, f.compile)
    if (trunk.fingerprint, trunk.precision, f.layer) != (checkpoint["fingerprint"], checkpoint["precision"],
                                                         checkpoint["layer"]):
        raise store.DataError(f"the {backbone} trunk here ({trunk.weights_used} weights {trunk.fingerprint}, "
                              f"{trunk.precision}, layer {f.layer}) is not the one the model was trained on "
                              f"({checkpoint['weights']} {checkpoint['fingerprint']}, {checkpoint['precision']}, "
                              f"layer {checkpoint['layer']}); rerun features and train")
    # One stereo pair per step: batches of 2, so a compiled trunk is compiled for that size.
    encoder = StereoEncoder(trunk, load_stats(f"data/features/{task}/{backbone}", trunk.channels), batch_size=2)
    kinematics = xarm.Kinematics(ARM_MOUNT)
    policy = GuidePickPolicy(checkpoint, kinematics)
    metrics, rows = rollout.evaluate(world_settings(params.guide_pick), policy, encoder, params.evaluate.guide_pick,
                                     params.evaluate.seed, checkpoint["primary"])
    kinematics.close()
    metrics["weights"] = trunk.weights_used
    store.write_json(f"reports/metrics/evaluate/{task}-{backbone}.json", metrics)
    store.write_csv(f"reports/plots/evaluate/{task}-{backbone}.csv", rows)
    by = ", ".join(f"{d} m {v['success_rate']:.0%}" for d, v in metrics["by_distance"].items())
    print(f"evaluate {task}-{backbone}: success {metrics['success_rate']:.1%} of {metrics['trials']} ({by})")


if __name__ == "__main__":
    run(main, "python -m stages.evaluate <task> <backbone>", with_backbone=True)
