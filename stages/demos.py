"""demos@<task>: scripted demonstrations in pybullet -> data/demos/<task>/, reports/metrics/demos/<task>.json.

The task's family does the work (pickbench/tasks/<family>/demos.py, found through the task registry).
"""
from pickbench.core import config, store
from pickbench.tasks import stage_module
from stages._main import run


def main(task: str) -> None:
    family = stage_module(task, "demos")
    metrics = family.stage(task, config.load(family.stage_sections(task)))
    store.write_metrics(f"reports/metrics/demos/{task}.json", metrics)
    print(f"demos {task}: {metrics['episodes']} episodes, {metrics['samples']} samples, "
          f"expert success {metrics['expert_success_rate']:.1%}")


if __name__ == "__main__":
    run(main, "python -m stages.demos <task>", args=("task",))
