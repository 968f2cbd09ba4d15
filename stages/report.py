"""report: reports/README.md, figures and summary tables from the metrics alone."""
from pathlib import Path

from pickbench.core import config
from pickbench.results import report
from stages._main import run


def write(root: Path, draw_strips: bool = True) -> None:
    """The report of the repository at root, with its params.yaml (draw_strips: report.write's)."""
    params = config.load(["profile", "report", "cobot_grasp_hard", "cobot_grasp_physics"], root / "params.yaml")
    report.write(root, params.report, params.profile, params.cobot_grasp_hard.look, params.cobot_grasp_physics,
                 draw_strips)


def main() -> None:
    write(Path.cwd())
    print("report: reports/README.md written")


if __name__ == "__main__":
    run(main, "python -m stages.report")
