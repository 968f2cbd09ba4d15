"""The stages' worker pool: results in job order, a job's error raised as itself, and a worker that dies stopping
the stage with a WorkerError instead of leaving it waiting forever (multiprocessing.Pool's behaviour)."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from pickbench.core.errors import ParamsError, WorkerError
from pickbench.core.pool import WORKERS_ENV, WorkerPool, worker_count


@pytest.fixture(autouse=True)
def two_workers(monkeypatch):
    monkeypatch.setenv(WORKERS_ENV, "2")


def _pool() -> WorkerPool:
    return WorkerPool(None, (), "demos guide_pick")


def test_results_come_in_job_order():
    with _pool() as workers:
        assert list(workers.map(abs, [-3, 1, -2, 5, -8])) == [3, 1, 2, 5, 8]


def test_a_jobs_error_is_raised_as_itself():
    with pytest.raises(ValueError, match="invalid literal"), _pool() as workers:
        list(workers.map(int, ["1", "x"]))


def test_a_worker_that_dies_stops_the_pool_with_a_message():
    # os._exit ends the worker process at once, as the out-of-memory killer's SIGKILL would.
    with pytest.raises(WorkerError, match=r"demos guide_pick: one of its 2 worker processes died: .* set "
                                          r"PICKBENCH_WORKERS below 2"):
        with _pool() as workers:
            list(workers.map(os._exit, [1, 1]))


def test_an_error_in_the_stage_does_not_wait_for_running_jobs():
    with pytest.raises(KeyError), _pool() as workers:
        workers.map(time.sleep, [120])  # started at once, as map starts its jobs
        time.sleep(1.0)  # the job is running
        processes = list(workers.executor._processes.values())
        raise KeyError("the stage's own error")
    # Leaving the pool stopped the workers, the running job's too, rather than leaving them to run it out.
    assert processes
    for process in processes:
        process.join(30)
        assert process.exitcode is not None, "leaving the pool on an error left a worker running its job"


def test_a_worker_that_fails_to_start_stops_the_pool_with_a_message():
    # int("x") raises in every worker's initializer; multiprocessing.Pool would restart them forever.
    with pytest.raises(WorkerError, match="failed while starting"):
        with WorkerPool(int, ("x",), "evaluate guide_pick") as workers:
            list(workers.map(abs, [1, 2]))


def test_a_worker_that_cannot_start_for_a_reason_it_can_say_says_it_without_a_traceback(tmp_path, capfd):
    # A DataError in every worker's initializer (here a shard folder without its manifest), as a temporary folder
    # that is not the user's own gives: printed as a stage prints it, then the pool's own message.
    from pickbench.core import store

    with pytest.raises(WorkerError, match="failed while starting \\(its message is above\\)"):
        with WorkerPool(store.read_manifest, (tmp_path,), "demos guide_pick") as workers:
            list(workers.map(abs, [1, 2]))
    err = capfd.readouterr().err
    # Once, though both workers failed alike.
    assert err.count(f"error: {tmp_path / 'manifest.json'} is missing") == 1 and "Traceback" not in err, err


def _exits_without_a_word(after: str = "") -> None:
    """A script leaving a pool on a job's error (one raising, many still pending) five times, then running
    `after`, must exit cleanly with nothing on stderr."""
    script = (
        "import time\n"
        "from concurrent.futures import process\n"
        "from pickbench.core.pool import WorkerPool\n"
        "def slow_wakeup(self):\n"
        "    if not self._closed:\n"
        "        time.sleep(0.5)\n"
        "        self._writer.send_bytes(b'')\n"
        "if __name__ == '__main__':\n"
        "    for _ in range(5):\n"
        "        try:\n"
        "            with WorkerPool(None, (), 'demos guide_pick', most=2) as workers:\n"
        "                list(workers.map(int, ['x'] + ['1'] * 200))\n"
        "        except ValueError:\n"
        "            pass\n"
        f"    {after or 'pass'}\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_an_error_leaves_no_traceback_of_the_pools_own_threads():
    # Under Executor.map's cancel-on-error, Python 3.11's management thread raised InvalidStateError in most of
    # these (a traceback after the stage's message).
    _exits_without_a_word()


def test_leaving_the_pool_on_an_error_leaves_no_management_thread_to_race_the_exit():
    # Python 3.11's exit hook wakes every executor's management thread through a pipe, without the lock that
    # thread holds to close it as it finishes. Here the hook pauses inside that window: a thread still
    # finishing closes the pipe under it and the exit prints a traceback (which once happened by chance in
    # make test on a loaded machine). The pool waits for the thread before it lets the error out.
    _exits_without_a_word("process._ThreadWakeup.wakeup = slow_wakeup  # only the exit hook wakes it from here on")


def test_the_worker_count_comes_from_the_environment_or_the_cores(monkeypatch):
    assert worker_count() == 2
    with WorkerPool(None, (), "demos guide_pick", most=1) as workers:
        assert list(workers.map(abs, [-1, -2])) == [1, 2]
    monkeypatch.delenv(WORKERS_ENV)
    assert worker_count() == len(os.sched_getaffinity(0))
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv(WORKERS_ENV, bad)
        with pytest.raises(ParamsError, match="PICKBENCH_WORKERS=.*whole number of 1 or more"):
            worker_count()
