"""The committed results are what the committed code produces: reports/ as the report stage writes it from the
committed metrics and per-trial rows, and a dvc.lock that records the committed code and params, so that a
change to pipeline code cannot land while claiming the old results."""
from __future__ import annotations

import pytest

from conftest import copy_paths, run
from pickbench.core import store
from pickbench.core.errors import DataError
from stages import report
from tools.lock import git_copy, unrecorded

# What the report stage reads (all held by git), and what it writes that git holds byte for byte. Its figures
# are compared by name only: a PNG's bytes follow the matplotlib and FreeType builds.
INPUTS = ["params.yaml", "reports/metrics/demos", "reports/metrics/features", "reports/metrics/train",
          "reports/metrics/evaluate", "reports/plots/train", "reports/plots/evaluate"]
WRITTEN = ["reports/README.md", "reports/metrics/summary.json"]
TABLES = "reports/plots/report"
FIGURES = "reports/figures"


def rewritten_report(source, dest) -> list[str]:
    """The report written again at dest from source's inputs, its strips' images left out (they are DVC-cached
    data, not in git); the names of the outputs that differ from source's, and of figures only one side has."""
    copy_paths(source, dest, INPUTS)
    report.write(dest, draw_strips=False)
    tables = sorted(p.relative_to(source).as_posix() for p in (source / TABLES).iterdir())
    differ = [name for name in WRITTEN + tables
              if not (dest / name).is_file() or (dest / name).read_bytes() != (source / name).read_bytes()]
    written = {p.name for p in (dest / TABLES).iterdir()}
    differ += [f"{TABLES}/{name} (not in source)" for name in written - {name.rsplit("/", 1)[1] for name in tables}]
    figures = {p.name for p in (source / FIGURES).iterdir()}
    drawn = {p.name for p in (dest / FIGURES).iterdir()} | {n for n in figures if n.endswith("_observations.png")}
    return differ + [f"{FIGURES}/{name} (on one side only)" for name in sorted(figures ^ drawn)]


def test_the_report_s_words_and_tables_need_no_strips(reproduced, tmp_path):
    """On the tiny run: written without data/strips, the report is the one the stage wrote with them."""
    assert rewritten_report(reproduced, tmp_path) == []



@pytest.mark.parametrize("task", ["guide_pick", "cobot_grasp"])
def test_strips_of_other_trials_than_the_per_trial_rows_pick_stop_the_report(reproduced, tmp_path, task):
    copy_paths(reproduced, tmp_path, INPUTS + ["data/strips"])
    for path in (tmp_path / "data/strips" / task).glob("*.npz"):
        arrays = store.load_arrays(path)  # each stored trial moved on by one
        store.save_arrays(path, arrays | {k: v + 1 for k, v in arrays.items() if k.endswith("_trial")})
    with pytest.raises(DataError, match=rf"data/strips/{task}/\w+\.npz holds trials .*rerun evaluate@{task}-"):
        report.write(tmp_path)


def test_the_committed_report_is_what_the_report_stage_writes_from_the_committed_results(root, tmp_path):
    differ = rewritten_report(root, tmp_path)
    assert differ == [], (f"the committed report is not what `dvc repro report` writes from the committed metrics "
                          f"(these differ: {', '.join(differ)}); run the report stage and commit what it wrote")


def test_the_committed_lock_records_the_committed_code_and_params(root, tmp_path):
    """`dvc status` on the committed files alone (a clean clone: no DVC cache, no data/): every stage's code and
    params are as dvc.lock records them, and only data git does not hold is missing."""
    git_copy(root, tmp_path)
    stale = unrecorded(tmp_path)
    assert stale == [], (f"dvc.lock does not record the committed code and params for {len(stale)} entries, e.g. "
                         f"{stale[:5]}: rerun what changed (`make repro`), or prove on the tiny profile that no "
                         f"output changed (`make record-lock BASE=main`), and commit dvc.lock and reports/")
