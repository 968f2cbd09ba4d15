"""demos@<task>: scripted demonstrations in pybullet -> data/demos/<task>/, reports/metrics/demos/<task>.json."""
from pickbench import cobot_scenes, config, demos, store
from pickbench.sim import cobot_grasp, guide_pick
from stages._main import run


def main(task: str) -> None:
    if task == "guide_pick":
        params = config.load(["seed", "guide_pick", "demos"])
        metrics = demos.record(guide_pick.world_settings(params.guide_pick), params.demos.guide_pick, params.seed,
                               f"data/demos/{task}")
    else:  # cobot_grasp and its harder variant, with cobot_grasp's demos settings
        params = config.load(["seed", task, "demos"])
        metrics = cobot_scenes.record(cobot_grasp.task_world(params, task), params.demos.cobot_grasp,
                                      params.seed, f"data/demos/{task}")
    store.write_metrics(f"reports/metrics/demos/{task}.json", metrics)
    print(f"demos {task}: {metrics['episodes']} episodes, {metrics['samples']} samples, "
          f"expert success {metrics['expert_success_rate']:.1%}")


if __name__ == "__main__":
    run(main, "python -m stages.demos <task>", with_backbone=False)
