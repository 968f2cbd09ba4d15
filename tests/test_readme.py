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
