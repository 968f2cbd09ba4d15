"""Shared fixtures: the repository root and a scene of the guide_pick world as committed in conf/."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tools.lock import fresh_copy

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", autouse=True)
def trunk_cache_folder(tmp_path_factory) -> Path:
    """Compiled trunks' libraries in the test session's own folder (inherited by the pipeline's processes), never
    in the user's cache: no test sees a library built outside this session."""
    from pickbench.vision.trunk_cache import CACHE_ENV

    folder = tmp_path_factory.mktemp("trunks")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_ENV, str(folder))
        yield folder


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread():
    """Torch on one thread in the test processes: they share the cores with each other and with the tiny run,
    and a thread pool wider than its share of them spins (the small toy trainings took 15 times as long). The
    pipeline's own processes keep torch's default."""
    import torch

    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper_params(tmp_path_factory) -> Path:
    """params.yaml composed from conf/ on the committed (paper) profile, in a temporary folder."""
    from pickbench.core.params import compose

    out = tmp_path_factory.mktemp("params") / "params.yaml"
    compose(ROOT, [], out)
    return out


@pytest.fixture(scope="session")
def tiny_params(tmp_path_factory) -> Path:
    """params.yaml composed on the tiny profile, as the tiny pipeline's copy has it (fresh_copy)."""
    from pickbench.core.params import compose

    out = tmp_path_factory.mktemp("params") / "params.yaml"
    compose(ROOT, ["profile=tiny"], out)
    return out


@pytest.fixture(scope="session")
def world(paper_params):
    from pickbench.core import config
    from pickbench.tasks.guide_pick.world import world_settings

    return world_settings(config.load(["guide_pick"], paper_params).guide_pick)


@pytest.fixture()
def scene(world):
    from pickbench.tasks.guide_pick.world import GuidePickScene

    s = GuidePickScene(world)
    yield s
    s.close()


def run(cmd, cwd, env=None):
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def copy_paths(source: Path, dest: Path, paths) -> None:
    """Copy files and folders, each to the same relative path under dest."""
    for path in paths:
        (dest / path).parent.mkdir(parents=True, exist_ok=True)
        copy = shutil.copytree if (source / path).is_dir() else shutil.copy2
        copy(source / path, dest / path)


@pytest.fixture(scope="session")
def env():
    """The pipeline's environment: this venv first on PATH, and one worker, so that a pool's jobs run in the
    stage's own process (pickbench/core/pool.py) while the other test processes use the other cores. The
    second run and the interruption tests run pools of two worker processes."""
    from pickbench.core.pool import WORKERS_ENV

    return {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}", WORKERS_ENV: "1"}


def copy_repo(source: Path, dest: Path) -> Path:
    """A whole checkout (its git history and DVC cache included) at dest, to run DVC in without touching the
    source. DVC hashes the copied files once more (its state is keyed by inode); the tiny copy takes a second."""
    shutil.copytree(source, dest, symlinks=True)
    return dest


def _shared_folder(tmp_path_factory) -> Path:
    """A folder all the test processes of this run share: the run's base folder under pytest-xdist (each worker
    has its own below it), else this process's own."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


USES_THE_TINY_RUN = "tiny_run"
USES_THE_SECOND_RUN = "second_run"
RUN_MINUTES = 60  # how long a test waits for a background run at most (it takes minutes; a stuck run fails)
# How much lower the test processes' CPU priority is than the tiny run's, once it has started: it is one chain of
# stages that the tests after it wait for, so it gets a core of its own when there are more processes than cores.
TESTS_NICENESS = 5
# The second run: one branch of each task again, in another fresh copy, with pools of two worker processes where
# the tiny run runs each pool's jobs in the stage's own process (tests/test_determinism.py compares the two).
SECOND_RUN_TARGETS = ["evaluate@guide_pick-mobilenet_v2", "evaluate@cobot_grasp-mnasnet1_0"]


def _uses(request, fixture: str) -> bool:
    return any(fixture in getattr(item, "fixturenames", ()) for item in request.session.items)


def _start(repo: Path, command: str, env: dict, niceness: int = 0) -> subprocess.Popen:
    """`command` in repo, in the background, its output in ../log.txt; ../done or ../failed when it ends."""
    with open(repo.parent / "log.txt", "w") as log:
        return subprocess.Popen(["sh", "-c", f"{command} && touch ../done || touch ../failed"], cwd=repo, env=env,
                                stdout=log, stderr=subprocess.STDOUT, preexec_fn=lambda: os.nice(niceness))


def _finished(folder: Path, what: str) -> Path:
    """folder's repo once its background run has finished; a failure is reported to each test that needs it."""
    deadline = time.monotonic() + RUN_MINUTES * 60
    while not (folder / "done").exists():
        if (folder / "failed").exists():
            pytest.fail(f"{what} failed: `dvc repro` said\n{(folder / 'log.txt').read_text()[-4000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"{what} did not finish in {RUN_MINUTES} minutes: {folder / 'log.txt'}")
        time.sleep(0.5)
    return folder / "pickbench"


@pytest.fixture(scope="session", autouse=True)
def tiny_run_started(request, root, env, tmp_path_factory):
    """The tiny pipeline, started in the background as the test session starts if a test of the session needs
    it, by the one test process that creates its folder; and the second run likewise, at the tests' priority.
    Tests that need them wait for them (tiny_run, second_run); meanwhile every test process runs the tests that do
    not. The process that started them waits for them at the end of its session, or stops them if the session is
    stopping early."""
    if not _uses(request, USES_THE_TINY_RUN):
        yield
        return
    folder = _shared_folder(tmp_path_factory) / "tiny"
    try:
        folder.mkdir()
    except FileExistsError:  # another process started it
        os.nice(TESTS_NICENESS)
        yield
        return
    runs = [_start(fresh_copy(root, folder / "pickbench"), "python -m tools.repro", env)]  # make repro's command
    if _uses(request, USES_THE_SECOND_RUN):
        from pickbench.core.pool import WORKERS_ENV

        second = _shared_folder(tmp_path_factory) / "second"
        second.mkdir()
        runs.append(_start(fresh_copy(root, second / "pickbench"), f"dvc repro {' '.join(SECOND_RUN_TARGETS)}",
                           {**env, WORKERS_ENV: "2"}, TESTS_NICENESS))
    os.nice(TESTS_NICENESS)  # after the tiny run's start: it keeps this process's priority of before
    yield
    for build in runs:
        if request.session.shouldfail or request.session.shouldstop:
            build.terminate()
        build.wait()


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The reproduced tiny pipeline (tiny_run_started), once it has finished. Tests never use it in place:
    `reproduced` and `reproduced_copy` are copies of it."""
    return _finished(_shared_folder(tmp_path_factory) / "tiny", "the tiny pipeline")


@pytest.fixture(scope="session")
def second_run(tiny_run, tmp_path_factory) -> Path:
    """The second run (SECOND_RUN_TARGETS), once it has finished; read in place, never changed."""
    return _finished(_shared_folder(tmp_path_factory) / "second", "the second run")


@pytest.fixture(scope="session")
def reproduced(tiny_run, tmp_path_factory) -> Path:
    """This test process's own copy of the reproduced tiny pipeline, for the tests that read it. DVC commands in
    it are this process's alone (DVC locks a checkout per command)."""
    return copy_repo(tiny_run, tmp_path_factory.mktemp("reproduced") / "pickbench")


@pytest.fixture()
def reproduced_copy(tiny_run, tmp_path) -> Path:
    """A test's private copy of the reproduced tiny pipeline, for a test that reruns or changes it."""
    return copy_repo(tiny_run, tmp_path / "pickbench")


def pytest_collection_modifyitems(items):
    """The tests that need the tiny pipeline after the others, which run while it is reproduced, and of those
    the experiment tests' group first: one chain in one process, the longest (pytest-xdist hands the tests out
    in this order)."""
    def waits(item) -> tuple[bool, bool]:
        return USES_THE_TINY_RUN in getattr(item, "fixturenames", ()), item.get_closest_marker("xdist_group") is None

    items.sort(key=waits)  # stable: order kept


STARTED = pytest.StashKey[float]()


def pytest_sessionstart(session):
    session.config.stash[STARTED] = time.monotonic()


def pytest_sessionfinish(session, exitstatus):
    """After a whole test run that passed (every test under tests/, none left out by -k or -m), its minutes,
    tests and machine class at tools/bench's TESTS_RUN (in pytest's cache folder), where make bench takes them
    into reports/bench.json. Only pytest-xdist's controlling process (or a run without it)."""
    config = session.config
    whole = (config.args_source == pytest.Config.ArgsSource.TESTPATHS and not config.option.keyword
             and not config.option.markexpr and not os.environ.get("PYTEST_XDIST_WORKER"))
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if exitstatus != 0 or not whole or reporter is None or reporter.stats.get("deselected"):
        return
    from tools.bench import TESTS_RUN
    from tools.bench.pipeline import write_make_test

    write_make_test(config.rootpath / TESTS_RUN, (time.monotonic() - config.stash[STARTED]) / 60,
                    len(reporter.stats.get("passed", [])))
