"""demos@<task>: scripted expert episodes in pybullet -> data/demos/<task>/, reports/metrics/demos/<task>.json."""
from pickbench import config, demos, store
from pickbench.sim.guide_pick import world_settings
from stages._main import run


def main(task: str) -> None:
    if task != "guide_pick":
        raise config.ParamsError(f"demos for {task!r} are not built yet; valid tasks here: guide_pick")
    params = config.load(["seed", "guide_pick", "demos"])
    metrics = demos.record(world_settings(params.guide_pick), params.demos.guide_pick, params.seed,
                           f"data/demos/{task}")
    store.write_json(f"reports/metrics/demos/{task}.json", metrics)
    print(f"demos {task}: {metrics['episodes']} episodes, {metrics['samples']} samples, "
          f"expert success {metrics['expert_success_rate']:.1%}")


if __name__ == "__main__":
    run(main, "python -m stages.demos <task>", with_backbone=False)
