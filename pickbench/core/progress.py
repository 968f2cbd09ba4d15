"""The stages' progress bars (tqdm), with a hold point that lets a test interrupt a stage mid-work.

PICKBENCH_HOLD="<bar description>@<fraction>" makes the bar of that description stop the stage once that share
of its total is done: it prints "pickbench: held at ..." on stderr and sleeps until a signal ends the process.
A test that kills a stage then hits real work in progress on any machine, however fast the stage runs.
Unset (always, outside such tests), a bar is plain tqdm.
"""
from __future__ import annotations

import math
import os
import sys
import time

from tqdm import tqdm

HOLD_ENV = "PICKBENCH_HOLD"


def _hold_at(desc: str, total: int | None) -> float:
    """How many units done hold this bar (inf: never)."""
    spec = os.environ.get(HOLD_ENV, "")
    name, _, fraction = spec.rpartition("@")
    if not spec or name != desc or total is None:
        return math.inf
    return max(1, math.ceil(float(fraction) * total))


class Progress(tqdm):
    """tqdm, counted one item at a time when iterated, that holds where PICKBENCH_HOLD says."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.hold_at = _hold_at(self.desc, self.total)

    def __iter__(self):
        for item in self.iterable:
            yield item
            self.update()

    def update(self, n=1):
        shown = super().update(n)
        if self.n >= self.hold_at:
            print(f"pickbench: held at {self.desc} {self.n}/{self.total}", file=sys.stderr, flush=True)
            # Until a signal ends the process, in short sleeps: Ctrl-C delivered to another of the stage's threads
            # (a pool's) only sets Python's flag, which the main thread acts on once its sleep returns.
            while True:
                time.sleep(0.1)
        return shown
