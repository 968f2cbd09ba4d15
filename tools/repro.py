"""`make repro`: `dvc repro` with its wall time recorded, for make bench's `pipeline.paper_repro_minutes` (what a
user waits for, not the sum of the stages' own times).

Each call keeps a record in RUNS, rewritten every HEARTBEAT seconds while it runs, so that a call killed midway
(a session that ends) still counts up to its last beat: a repro longer than one sitting goes on in the next call,
and its calls add up (timed_repro). A record says what the call started from (outputs under data/, the DVC
cache, the trunk cache: empty or not; `dvc status` leaves listings of the code folders, *.dir, in a cache that
holds no data), how it ended, and the dvc.lock it left.
"""
from __future__ import annotations

import hashlib
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

from pickbench.core import store
from pickbench.core.errors import DataError
from pickbench.core.machine import cpu, machine_class
from pickbench.vision import trunk_cache

RUNS = Path(".dvc/tmp/pickbench_repro_runs.json")
HEARTBEAT = 30.0  # seconds between a running call's updates of its record
LOCK = Path("dvc.lock")


def _empty(folder: Path, but: str = "") -> bool:
    """No file in folder (none but names ending in `but`)."""
    return not folder.is_dir() or not any(path.is_file() and not (but and path.name.endswith(but))
                                          for path in folder.rglob("*"))


def lock_md5(lock: Path = LOCK) -> str | None:
    return hashlib.md5(lock.read_bytes()).hexdigest() if lock.exists() else None


def read_runs(path: Path = RUNS) -> list[dict]:
    if not path.exists():
        return []
    runs = store.read_json(path, "make repro's timing records")
    if not isinstance(runs, list):
        raise DataError(f"{path} is not a list of make repro's timing records; delete it (it only times repros)")
    return runs


def main(argv: list[str]) -> int:
    """`dvc repro ARGS`, recorded in RUNS; its exit status."""
    params = yaml.safe_load(Path("params.yaml").read_text()) if Path("params.yaml").exists() else {}
    record = {"start": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "seconds": 0.0, "returncode": None,
              "args": argv, "class": machine_class(cpu()[1]), "profile": (params or {}).get("profile"),
              "data_empty": _empty(Path("data")), "dvc_cache_empty": _empty(Path(".dvc/cache"), but=".dir"),
              "trunk_cache_empty": _empty(trunk_cache.cache_dir()), "lock": None}
    runs = read_runs() + [record]
    began, guard, done = time.monotonic(), threading.Lock(), threading.Event()

    def save() -> None:
        with guard:
            record["seconds"] = round(time.monotonic() - began, 1)
            store.write_json(RUNS, runs)

    def beat() -> None:
        while not done.wait(HEARTBEAT):
            save()

    save()
    threading.Thread(target=beat, daemon=True).start()
    child = subprocess.Popen(["dvc", "repro", *argv])
    while True:
        try:
            returncode = child.wait()
            break
        except KeyboardInterrupt:  # dvc had the same Ctrl-C (one process group): it stops cleanly, then we record
            continue
    done.set()
    record["returncode"], record["lock"] = returncode, lock_md5()
    save()
    return returncode


def timed_repro(runs: list[dict], lock: str | None) -> dict | None:
    """The timed repro that left dvc.lock (md5 `lock`): the calls from the last one that started from nothing
    (no output under data/, an empty DVC cache) to the last call, which must have ended well and left this lock,
    all on one profile and machine class; {minutes (their wall times summed), calls, start, profile, class,
    trunk_cache_empty (of the first call)}, or None where the calls do not make one (the lock is another's, the
    last call failed or is still running, no call started from nothing, or the calls mix profiles or classes)."""
    if not runs or lock is None or runs[-1]["returncode"] != 0 or runs[-1]["lock"] != lock:
        return None
    starts = [i for i, call in enumerate(runs) if call["data_empty"] and call["dvc_cache_empty"]]
    if not starts:
        return None
    calls = runs[starts[-1]:]
    if len({(call["profile"], call["class"]) for call in calls}) > 1:
        return None
    return {"minutes": sum(call["seconds"] for call in calls) / 60, "calls": len(calls), "start": calls[0]["start"],
            "profile": calls[0]["profile"], "class": calls[0]["class"],
            "trunk_cache_empty": calls[0]["trunk_cache_empty"]}


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
