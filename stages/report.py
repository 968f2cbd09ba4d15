"""report: reports/README.md, figures and summary tables from the metrics alone."""
from pathlib import Path

from pickbench.core import config
from pickbench.results import report
from stages._main import run


def main() -> None:
    params = config.load(["profile", "report", "cobot_grasp_hard", "cobot_grasp_physics"])
    report.write(Path.cwd(), params.report, params.profile, params.cobot_grasp_hard.look,
                 params.cobot_grasp_physics)
    print("report: reports/README.md written")


if __name__ == "__main__":
    run(main, "python -m stages.report")
