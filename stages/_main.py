"""What every stage entry point shares: argument checks, a plain message instead of a traceback, and a quick end."""
from __future__ import annotations

import os
import sys

from pickbench.core.config import check_backbone, check_task
from pickbench.core.errors import DataError, ParamsError, TrainingError, WorkerError

CHECKS = {"task": check_task, "backbone": check_backbone}


def end_now() -> None:
    """Leave the process at once, skipping the interpreter's teardown: with torch imported it took 1-2 s of
    every stage's time (docs/speed.md) and freed nothing a stage leaves behind. Called only once the stage's
    outputs are renamed into place and its workers have exited; Python's own streams are flushed first."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def run(main, usage: str, args: tuple[str, ...] = ()) -> None:
    """main(*argv) where argv names what `args` lists (task, backbone; each checked), then end_now()."""
    given = sys.argv[1:]
    if len(given) != len(args):
        sys.exit(f"usage: {usage}")
    try:
        for kind, value in zip(args, given):
            CHECKS[kind](value)
        main(*given)
    except (ParamsError, DataError, TrainingError, WorkerError) as error:
        sys.exit(f"error: {error}")
    end_now()
