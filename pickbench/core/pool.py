"""The one way the stages run worker processes: spawned (pybullet and torch threads do not survive a fork), and
a worker that dies stops the stage with a message. A pool of one worker runs its jobs in the stage's process.
With $PICKBENCH_RAY set to a Ray cluster's address, the workers are Ray actors there instead (RayWorkers); the
results are the same, bit for bit.

multiprocessing.Pool replaces a worker killed from outside (the out-of-memory killer, a stray `kill`) with a
fresh one, but the job it held never completes, so the stage waited forever. concurrent.futures marks the
pool broken instead, and WorkerPool turns that into a WorkerError that names the stage and PICKBENCH_WORKERS.
(A worker whose initializer raises ends the same way; Pool started replacements that failed again, forever.
A ParamsError or DataError there, such as a temporary folder that is not the user's own, is printed once, as
the stage prints it, not as a traceback.)
"""
from __future__ import annotations

import atexit
import multiprocessing as mp
import os
import pickle
import sys
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from pickbench.core.errors import DataError, ParamsError, WorkerError

# Worker processes per pool. Not a param: every result is the same for any number of workers, so changing it
# (a bigger machine, less memory) reruns nothing.
WORKERS_ENV = "PICKBENCH_WORKERS"
# How long leaving a pool on an error waits for its management thread to finish (it takes milliseconds once the
# workers are stopped): a bound, so that a thread stuck for any reason cannot hold the stage's error back.
MANAGER_JOIN_SECONDS = 30
# Where the workers run, not a param either: unset, local processes; else the address of a Ray cluster, as
# ray.init takes it: `local` (a private instance for each stage), `auto` (the one `ray start --head` runs on this
# machine) or `<head's host>:6379` (this machine a node of that cluster). Ray is the package's `ray` extra.
RAY_ENV = "PICKBENCH_RAY"
# What a Ray worker needs of the stage's environment (a cluster's workers have the environment of `ray start`):
# where the ImageNet files are, for the trunks that guide_pick's evaluation workers build.
RAY_FORWARDED = ("TORCH_HOME",)


def _end_now() -> None:
    """A worker's last step once the pool has stopped it: out at once, as stages/_main.end_now, without the
    interpreter's teardown (1-2 s with torch imported, which the stage waited for). An atexit callback: it runs
    after multiprocessing has cleaned up and flushed the worker's streams, which it does before exiting."""
    os._exit(0)


def _start_worker(initializer, initargs: tuple, reported) -> None:
    """A worker's initializer, its plain-message errors printed as stages print them (stages/_main.py), by the
    first worker to fail only (`reported`, shared by the pool's workers: they start alike and fail alike); the
    worker then ends, and WorkerPool's WorkerError names the stage. os._exit: the pool logs the traceback of
    anything raised out of an initializer, SystemExit included."""
    atexit.register(_end_now)
    if initializer is None:
        return
    try:
        initializer(*initargs)
    except (ParamsError, DataError) as error:
        with reported.get_lock():
            if not reported.value:
                reported.value = True
                print(f"error: {error}", file=sys.stderr, flush=True)
        os._exit(1)


def worker_count(default: int | None = None) -> int:
    """$PICKBENCH_WORKERS, else `default`, else the number of cores this process may run on."""
    value = os.environ.get(WORKERS_ENV, "").strip()
    if not value:
        return default or len(os.sched_getaffinity(0))
    if not value.isdigit() or int(value) < 1:
        raise ParamsError(f"{WORKERS_ENV}={value!r}: expected the number of worker processes, a whole number of 1 "
                          f"or more (unset: one per core)")
    return int(value)


class Workers:
    """What `with WorkerPool(...)` gives: `map`, which starts the jobs at once and yields the results in job
    order, each job to the next free worker.

    Unlike Executor.map, this map cancels no job when a result raises. When WorkerPool then stops the workers,
    Python 3.11's pool management thread fails every job still pending, and calling set_exception on a job
    already cancelled raised InvalidStateError in that thread, a traceback after the stage's own message
    (CPython gh-107219; newer Pythons ignore it there)."""

    def __init__(self, executor: ProcessPoolExecutor):
        self.executor = executor

    def map(self, fn, jobs):
        futures = [self.executor.submit(fn, job) for job in jobs]
        futures.reverse()

        def results():
            while futures:
                yield futures.pop().result()  # popped, so that a result is freed once it has been used

        return results()


def _as_sent(result):
    """The result as a worker process's reaches the stage: pickled and unpickled."""
    return pickle.loads(pickle.dumps(result, pickle.HIGHEST_PROTOCOL))


class InProcess:
    """Workers for a pool of one: the initializer and the jobs run in the stage's own process, as one worker
    process would run them, without starting one (its imports took seconds, most of a tiny stage). `map` runs
    each job as its result is asked for. A result comes through pickle, as from a worker: objects it shares
    with the stage become its own copies, so what the stage saves from it (a checkpoint's pickle) is byte for
    byte what it saves from a worker's. torch's thread count, which initializers set to one, is the stage's own
    again when the pool ends."""

    def __init__(self, initializer, initargs: tuple):
        torch = sys.modules.get("torch")  # imported by the initializer's module if it uses torch at all
        self.restore = (torch.set_num_threads, torch.get_num_threads()) if torch else None
        if initializer is not None:
            initializer(*initargs)

    def map(self, fn, jobs):
        return (_as_sent(fn(job)) for job in jobs)

    def close(self) -> None:
        if self.restore:
            set_threads, threads = self.restore
            set_threads(threads)


def ray_address() -> str | None:
    """$PICKBENCH_RAY, or None where the pools run local processes."""
    return os.environ.get(RAY_ENV, "").strip() or None


def _ray():
    """The ray module, connected to $PICKBENCH_RAY's cluster once per process. The connection ends with the
    process: a `local` instance's processes end with it, and a cluster stops the actors of a driver that has gone
    (a stage ends by os._exit, so atexit's ray.shutdown would not run)."""
    try:
        import ray
    except ImportError:
        raise ParamsError(f"{RAY_ENV}={ray_address()!r} asks for a Ray cluster, and ray is not installed: "
                          f"`pip install -e '.[ray]'`, or unset {RAY_ENV} to run the workers as local "
                          f"processes") from None
    if not ray.is_initialized():
        env = {name: os.environ[name] for name in RAY_FORWARDED if name in os.environ}
        try:
            ray.init(address=ray_address(), include_dashboard=False, logging_level="ERROR",
                     runtime_env={"env_vars": env})
        except ConnectionError as error:
            raise ParamsError(f"{RAY_ENV}={ray_address()!r}: no Ray cluster there ({error}). Start one with "
                              f"`ray start --head` (`auto` then finds it), or use `local` for a private "
                              f"instance") from None
    return ray


def shared_queue():
    """A queue that a pool's workers put to and the stage gets from: Ray's where the pools run on Ray,
    multiprocessing's otherwise."""
    if ray_address():
        _ray()
        from ray.util.queue import Queue
        return Queue(actor_options={"num_cpus": 0})
    return mp.get_context("spawn").Queue()


class RayWorker:
    """A pool's worker as a Ray actor (RayWorkers): the initializer, then jobs one at a time. Jobs and results
    travel as pickle bytes, as they do to and from a worker process, so a job gets writable arrays and the stage
    gets back the same objects, down to a checkpoint's pickle structure (Ray's own serialization hands out
    read-only arrays)."""

    def start(self, sent: bytes) -> None:
        initializer, initargs = pickle.loads(sent)
        if initializer is not None:
            initializer(*initargs)

    def run(self, sent: bytes) -> bytes:
        fn, job = pickle.loads(sent)
        return pickle.dumps(fn(job), pickle.HIGHEST_PROTOCOL)


class RayWorkers:
    """Workers for a pool on a Ray cluster: one RayWorker actor (one CPU) per worker. `map` starts the jobs at
    once, each to the next free actor, and yields the results in job order. A job's error is raised as itself,
    an actor that dies as a WorkerError."""

    def __init__(self, ray, actors: list, stage: str):
        self.ray, self.actors, self.stage = ray, actors, stage

    def get(self, ref):
        try:
            return self.ray.get(ref)
        except self.ray.exceptions.RayTaskError as error:
            if error.cause is None:  # an exception Ray could not send back: its traceback says what it was
                raise
            raise error.cause from error  # the job's own exception, as a worker process's comes
        except self.ray.exceptions.RayActorError as error:
            reason = str(error).strip().splitlines()[0]
            raise WorkerError(f"{self.stage}: one of its {len(self.actors)} Ray workers died ({reason}); nothing "
                              f"was written. Rerun it; if memory ran out, set {WORKERS_ENV} below "
                              f"{len(self.actors)}") from None

    def start(self, initializer, initargs: tuple) -> None:
        sent = pickle.dumps((initializer, initargs), pickle.HIGHEST_PROTOCOL)
        for ref in [actor.start.remote(sent) for actor in self.actors]:
            self.get(ref)

    def map(self, fn, jobs):
        jobs = [pickle.dumps((fn, job), pickle.HIGHEST_PROTOCOL) for job in jobs]
        jobs.reverse()  # popped from the end: job 0 first
        total, running, done, idle = len(jobs), {}, {}, list(self.actors)

        def start_jobs():
            while idle and jobs:
                actor, index = idle.pop(), total - len(jobs)
                running[actor.run.remote(jobs.pop())] = (index, actor)

        def results():
            for i in range(total):
                while i not in done:
                    [ref], _ = self.ray.wait(list(running), num_returns=1)
                    k, actor = running.pop(ref)
                    done[k] = self.get(ref)
                    idle.append(actor)
                    start_jobs()
                yield pickle.loads(done.pop(i))  # popped, so that a result is freed once it has been used

        start_jobs()
        return results()

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)  # running jobs included


class WorkerPool:
    """`with WorkerPool(...) as workers:` gives Workers (`workers.map` yields in job order), InProcess where the
    pool has one worker, or RayWorkers where $PICKBENCH_RAY names a Ray cluster. Leaving the block on an error
    stops the workers at once, running jobs included."""

    def __init__(self, initializer, initargs: tuple, stage: str, most: int | None = None):
        """worker_count() processes, or `most` where that is fewer (a pool of jobs that are fewer than cores);
        on Ray, at most the cluster's CPUs."""
        self.stage = stage
        self.workers = worker_count() if most is None else min(worker_count(), most)
        self.start, self.in_process, self.ray_workers = (initializer, initargs), None, None
        if ray_address():
            ray = _ray()
            cpus = int(ray.cluster_resources().get("CPU", 1))
            self.workers = max(1, min(worker_count(default=cpus), cpus, cpus if most is None else most))
            actor = ray.remote(num_cpus=1)(RayWorker)
            self.ray_workers = RayWorkers(ray, [actor.remote() for _ in range(self.workers)], stage)
            return
        if self.workers == 1:
            return
        context = mp.get_context("spawn")
        self.executor = ProcessPoolExecutor(self.workers, mp_context=context, initializer=_start_worker,
                                            initargs=(initializer, initargs, context.Value("b", False)))

    def __enter__(self) -> Workers | InProcess | RayWorkers:
        if self.ray_workers is not None:
            try:
                self.ray_workers.start(*self.start)
            except BaseException:
                self.ray_workers.close()
                raise
            return self.ray_workers
        if self.workers == 1:
            self.in_process = InProcess(*self.start)
            return self.in_process
        return Workers(self.executor)

    def __exit__(self, kind, error, traceback) -> bool:
        if self.ray_workers is not None:
            self.ray_workers.close()
            return False
        if self.workers == 1:
            if self.in_process is not None:
                self.in_process.close()
            return False
        if error is None:
            self.executor.shutdown(wait=True)
            return False
        # shutdown alone would wait for the running jobs (a cobot training session runs for minutes); Python
        # 3.14's terminate_workers() does this.
        for process in list((self.executor._processes or {}).values()):
            process.terminate()
        manager = self.executor._executor_manager_thread  # shutdown forgets it
        self.executor.shutdown(wait=False)  # no cancel_futures: see Workers
        if manager is not None:
            # The management thread sees its workers gone, fails the pending jobs and closes its wakeup pipe;
            # this process must not exit before it has: Python 3.11's exit hook writes to that pipe without the
            # lock its close holds, and an exit racing the close printed "Exception ignored ... Bad file
            # descriptor" after the stage's message (seen in make test on a loaded machine).
            manager.join(MANAGER_JOIN_SECONDS)
        if isinstance(error, BrokenProcessPool):
            raise WorkerError(
                f"{self.stage}: one of its {self.workers} worker processes died: killed (the out-of-memory killer "
                f"says so in `dmesg | tail`) or failed while starting (its message is above); nothing was "
                f"written. Rerun it; if memory ran out, set {WORKERS_ENV} below {self.workers}") from None
        return False
