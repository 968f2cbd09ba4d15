"""check_params: every section of params.yaml checked before any other stage runs -> data/params_checked.txt.

Every stage depends on that file, so `dvc repro` runs this stage first: a misspelt key, a value out of range or
an object that cannot be grasped stops the pipeline in seconds, with what would be valid, not after the upstream
stages. The file's text never changes, so a params change reruns no stage through it. Whether an object can be
grasped is tried in physics once per machine and cached (pickbench/tasks/cobot_grasp/graspable.py): about 3 s an
object on one core the first time.
"""
from pickbench.core import config, store
from pickbench.tasks.cobot_grasp import graspable
from stages._main import run

OUT = "data/params_checked.txt"


def main() -> None:
    config.check_all()
    graspable.check(config.load(["guide_pick", "cobot_grasp", "cobot_grasp_hard"]))
    store.atomic_write_bytes(OUT, b"params.yaml passed every check\n")
    print("check_params: params.yaml passed every check")


if __name__ == "__main__":
    run(main, "python -m stages.check_params")
