"""The README's figures written by hand from committed results say what those results say (the generated ones,
reports/README.md and the Speed table, are checked where they are written)."""
from __future__ import annotations

import json
import re

STAGE_WORDS = {"demos": "demos", "features": "features", "train": "training", "evaluate": "evaluate"}


def test_the_readme_names_the_committed_metrics_largest_stage(root):
    peaks = {path: json.loads(path.read_text())["peak_rss_mib"] for path in (root / "reports/metrics").glob("*/*.json")}
    largest = max(peaks, key=peaks.get)
    task, backbone = largest.stem.rsplit("-", 1)
    text = " ".join((root / "README.md").read_text().split())
    claim = re.search(r"every stage stays under (\d+) GiB \(the largest, (\w+) (\w+) on (\w+), (\d+) MiB\)", text)
    assert claim, "README.md's Memory paragraph no longer names the largest stage in the words this test reads"
    assert claim.groups()[1:] == (task, STAGE_WORDS[largest.parent.name], backbone, f"{peaks[largest]:.0f}"), \
        f"README.md's largest stage differs from the committed metrics: {largest} at {peaks[largest]} MiB"
    assert peaks[largest] < int(claim.group(1)) * 1024


def test_the_readme_names_each_task_s_best_backbone_as_the_committed_summary_does(root):
    summary = json.loads((root / "reports/metrics/summary.json").read_text())
    text = " ".join((root / "README.md").read_text().split())
    for task, pairs in summary.items():
        claim = re.search(rf"{task} (\w+) ([\d.]+) % \[([\d.]+), ([\d.]+)\]", text)
        assert claim, f"README.md's Results no longer name {task}'s best backbone in the words this test reads"
        best = max(pair["success_rate"] for pair in pairs.values())
        backbone, *figures = claim.groups()
        assert pairs.get(backbone, {}).get("success_rate") == best, \
            f"README.md names {backbone} as {task}'s best; the committed summary's best rate is {best:.3f}"
        wanted = [f"{100 * x:.1f}" for x in [best, *pairs[backbone]["ci95"]]]
        assert figures == wanted, f"README.md gives {task}'s best as {figures}; the committed summary says {wanted}"
