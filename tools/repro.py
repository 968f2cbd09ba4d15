"""`make repro`: `dvc repro` with its wall time recorded, for make bench's `pipeline.paper_repro_minutes` (what a
user waits for, not the sum of the stages' own times).

Each call keeps a record in RUNS, rewritten every HEARTBEAT seconds while it runs, so that a call killed midway
(a session that ends) still counts up to its last beat: a repro longer than one sitting goes on in the next call,
and its calls add up (timed_repro). A record says what the call started from (outputs under data/, the DVC
cache, the trunk cache: empty or not; `dvc status` leaves listings of the code folders, *.dir, in a cache that
holds no data; the dvc.lock it found), how it ended, and the dvc.lock it left (at its last beat, if killed).
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from pickbench.core import config, store
from pickbench.core.errors import DataError, ParamsError
from pickbench.core.machine import cpu, machine_class
from pickbench.vision import trunk_cache

RUNS = Path(".dvc/tmp/pickbench_repro_runs.json")
HEARTBEAT = 30.0  # seconds between a running call's updates of its record
LOCK = Path("dvc.lock")
KEYS = ("id", "start", "seconds", "returncode", "args", "class", "profile", "data_empty", "dvc_cache_empty",
        "trunk_cache_empty", "lock_before", "lock")


def _empty(folder: Path, but: str = "") -> bool:
    """No file in folder (none but names ending in `but`)."""
    return not folder.is_dir() or not any(path.is_file() and not (but and path.name.endswith(but))
                                          for path in folder.rglob("*"))


def lock_md5(lock: Path = LOCK) -> str | None:
    return hashlib.md5(lock.read_bytes()).hexdigest() if lock.exists() else None


def read_runs(path: Path = RUNS) -> list[dict]:
    """The records main wrote, oldest first; a file that is not such a list stops with what to do."""
    if not path.exists():
        return []
    runs = store.read_json(path, "make repro's timing records")
    if not isinstance(runs, list) or not all(isinstance(r, dict) and set(KEYS) <= set(r) for r in runs):
        raise DataError(f"{path} is not a list of make repro's timing records (each with {', '.join(KEYS)}); "
                        f"delete it: it only times repros")
    return runs


def _dvc_cache() -> Path:
    """Where this checkout's DVC cache is (`dvc cache dir`: cache.dir may point elsewhere)."""
    done = subprocess.run(["dvc", "cache", "dir"], capture_output=True, text=True)
    return Path(done.stdout.strip()) if done.returncode == 0 and done.stdout.strip() else Path(".dvc/cache")


def _save(record: dict) -> None:
    """Put record into RUNS in place of its earlier state, under a file lock: two calls may run at once (DVC
    refuses the second, whose record says so)."""
    RUNS.parent.mkdir(parents=True, exist_ok=True)
    with open(RUNS.with_name(RUNS.name + ".lock"), "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        runs = [r for r in read_runs() if r["id"] != record["id"]]
        store.write_json(RUNS, runs + [record])


def main(argv: list[str]) -> int:
    """`dvc repro ARGS`, recorded in RUNS; its exit status. Ctrl-C, SIGTERM and SIGHUP go to dvc and its stage,
    which stop as when they get them from a terminal; the record is then finished as for any other end."""
    lock = lock_md5()
    record = {"id": f"{time.time_ns()}-{os.getpid()}", "start": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "seconds": 0.0, "returncode": None, "args": argv, "class": machine_class(cpu()[1]),
              "profile": config.read().get("profile"), "data_empty": _empty(Path("data")),
              "dvc_cache_empty": _empty(_dvc_cache(), but=".dir"), "trunk_cache_empty": _empty(trunk_cache.cache_dir()),
              "lock_before": lock, "lock": lock}
    began, done = time.monotonic(), threading.Event()

    def save() -> None:
        record["seconds"], record["lock"] = round(time.monotonic() - began, 1), lock_md5()
        _save(record)

    def beat() -> None:
        while not done.wait(HEARTBEAT):
            save()

    save()
    # dvc and its stage in a process group of their own, to which this process passes Ctrl-C, SIGTERM and
    # SIGHUP: dvc alone, stopped by SIGTERM, would leave its stage running.
    child = subprocess.Popen(["dvc", "repro", *argv], process_group=0)

    def pass_on(number, _frame) -> None:
        try:
            os.killpg(child.pid, number)
        except ProcessLookupError:  # it has ended
            pass

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, pass_on)
    beating = threading.Thread(target=beat, daemon=True)
    beating.start()
    returncode = child.wait()
    done.set()
    beating.join()
    record["returncode"] = returncode
    save()
    return returncode


def _full(call: dict) -> bool:
    """A call of the whole pipeline (no targets: its arguments are flags only) that ended well."""
    return call["returncode"] == 0 and all(arg.startswith("-") for arg in call["args"])


def timed_repro(runs: list[dict], lock: str | None) -> dict | None:
    """The timed repro that left dvc.lock (md5 `lock`): the calls from the last one that started from nothing
    (no output under data/, a DVC cache without data) to the first after it of the whole pipeline that ended
    well (_full), each finished call starting from the lock the one before left (no rerun outside make repro in
    between), all on one profile and machine class, and any call after it leaving the lock as it was;
    {minutes (their wall times summed), calls, start, profile, class, trunk_cache_empty (of the first call)}, or
    None where the calls do not make one."""
    starts = [i for i, call in enumerate(runs) if call["data_empty"] and call["dvc_cache_empty"]]
    if lock is None or not starts:
        return None
    chain = runs[starts[-1]:]
    ends = [i for i, call in enumerate(chain) if _full(call)]
    if not ends:
        return None
    calls, after = chain[:ends[0] + 1], chain[ends[0] + 1:]
    if calls[-1]["lock"] != lock or any(call["lock"] != lock or call["lock_before"] != lock for call in after):
        return None
    if any(later["lock_before"] != earlier["lock"] for earlier, later in zip(calls, calls[1:])
           if earlier["returncode"] is not None):
        return None
    if len({(call["profile"], call["class"]) for call in calls}) > 1:
        return None
    return {"minutes": sum(call["seconds"] for call in calls) / 60, "calls": len(calls), "start": calls[0]["start"],
            "profile": calls[0]["profile"], "class": calls[0]["class"],
            "trunk_cache_empty": calls[0]["trunk_cache_empty"]}


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except (DataError, ParamsError) as error:  # a message, not a traceback, as the stages give
        sys.exit(f"error: {error}")
