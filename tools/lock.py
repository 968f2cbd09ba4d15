"""A code change that changes no output, recorded in dvc.lock without rerunning the stages it touches.

    make record-lock BASE=main     # = python -m tools.lock prove main

DVC calls every stage that depends on changed code changed, and the paper profile's rerun takes hours. Where
the change provably leaves every output as it was (a refactor, a faster path to the same numbers), `prove`
shows it and records it:

1. the tiny profile is reproduced twice, side by side: from BASE's files and from the working tree's (tracked and
   untracked-but-not-ignored), each in a fresh copy (fresh_copy);
2. every stage's outputs are compared (differences): data by hash, metrics without their timings and memory
   (is_measurement). The report stage is left out: its text quotes the timings; tests/test_release.py checks that
   the committed report is what the report code writes from the committed results;
3. only if none differs, dvc.lock records the working tree's code (record): every code dependency (neither params
   nor another stage's output) is hashed again; outputs and data dependencies keep the hashes the lock has. A
   stage whose command, params or data dependencies differ from the lock is refused: it computes something else,
   and must rerun (`make repro`).

What it proves is the tiny profile's outputs: a change to a path only the paper profile takes (compiled trunks,
bf16) needs that path's own bit-identity test beside it.
"""
from __future__ import annotations

import argparse
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from pickbench.core.errors import DataError
from pickbench.core.params import compose
from pickbench.core.pool import WORKERS_ENV
from pickbench.core.progress import Progress

TINY = ["profile=tiny"]
LEFT_OUT_OF_A_FRESH_COPY = ("dvc.lock", "reports")  # a fresh copy's run writes its own
UNCOMPARED = ("report",)  # its text quotes the timings (see the module's docstring)


def _git(args: list[str], cwd: Path) -> str:
    done = subprocess.run(["git", "-c", "user.email=pickbench@localhost", "-c", "user.name=pickbench", *args],
                          cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise DataError(f"git {' '.join(args)} failed in {cwd}: {done.stderr.strip()}")
    return done.stdout


def _commit_all(dest: Path) -> None:
    """dest as a git repository of one commit: DVC runs in a git checkout."""
    _git(["init", "-q"], dest)
    _git(["add", "-A"], dest)
    _git(["commit", "-q", "-m", "copy"], dest)


def git_copy(root: Path, dest: Path, leave_out=(), rev: str | None = None) -> list[str]:
    """A copy of root's working tree (tracked and untracked-but-not-ignored files), or of commit `rev`'s files,
    but for the paths under leave_out, as a fresh git repo of one commit; the names git listed."""
    left_out = lambda name: any(name == out or name.startswith(out + "/") for out in leave_out)  # noqa: E731
    if rev is None:
        listed = _git(["ls-files", "--cached", "--others", "--exclude-standard"], root).splitlines()
        for name in listed:
            if (root / name).is_file() and not left_out(name):  # a tracked file deleted here is left out
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(root / name, dest / name)
    else:
        archive = subprocess.run(["git", "archive", "--format=tar", rev], cwd=root, capture_output=True)
        if archive.returncode != 0:
            raise DataError(f"git archive {rev} failed in {root}: {archive.stderr.decode().strip()}")
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            members = [m for m in tar.getmembers() if m.isfile() and not left_out(m.name)]
            tar.extractall(dest, members=members, filter="data")
        listed = [m.name for m in members]
    _commit_all(dest)
    return listed


def fresh_copy(root: Path, dest: Path, *overrides: str, rev: str | None = None) -> Path:
    """A copy of the working tree (or of commit `rev`) as a fresh git repo, without dvc.lock or reports, with
    params.yaml composed on the tiny profile (and the overrides)."""
    git_copy(root, dest, leave_out=LEFT_OUT_OF_A_FRESH_COPY, rev=rev)
    compose(dest, [*TINY, *overrides], dest / "params.yaml")
    return dest


def is_measurement(key: str) -> bool:
    """Keys that measure the machine, not the results: timings (names ending in per_second, or holding
    'seconds', as policy_seconds_per_scene does) and the peak memory every stage records."""
    return "seconds" in key or key.endswith("per_second") or key == "peak_rss_mib"


def untimed(value):
    """A metrics value without its machine measurements (is_measurement), in dicts and in lists of them (a train
    stage's by_seed)."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if not is_measurement(k)}
    if isinstance(value, list):
        return [untimed(v) for v in value]
    return value


def lock_stages(repo: Path) -> dict:
    """dvc.lock's stages. CSafeLoader where PyYAML has it: the tiny lock takes half a second a read without."""
    import yaml

    return yaml.load((repo / "dvc.lock").read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))["stages"]


def stage_result(repo: Path, stage: str, stages: dict | None = None) -> dict:
    """What a stage produced, from dvc.lock (or its `stages`, read once by lock_stages): data outputs by hash,
    metrics JSON without timings."""
    out = {}
    for entry in (stages or lock_stages(repo))[stage]["outs"]:
        path = entry["path"]
        out[path] = untimed(json.loads((repo / path).read_text())) if path.endswith(".json") else entry["md5"]
    return out


def differences(before: Path, after: Path, stages=None) -> list[str]:
    """Where two reproduced checkouts' stages (`stages`, or all but UNCOMPARED) differ: a stage only one ran, or
    an output that is not the same (stage_result), as 'stage: path' lines."""
    ours, theirs = lock_stages(before), lock_stages(after)
    names = sorted((set(ours) | set(theirs)) - set(UNCOMPARED)) if stages is None else list(stages)
    differ = [f"{stage}: run on one side only" for stage in names if (stage in ours) != (stage in theirs)]
    for stage in (s for s in names if s in ours and s in theirs):
        a, b = stage_result(before, stage, ours), stage_result(after, stage, theirs)
        differ += [f"{stage}: {path}" for path in sorted(set(a) | set(b)) if a.get(path) != b.get(path)]
    return differ


def unrecorded(repo: Path) -> list[str]:
    """`dvc status` of a checkout: what its dvc.lock does not record, outputs git does not hold aside (a clean
    clone has no data and no DVC cache), as 'stage: what' lines; none where the lock records its code and
    params."""
    done = subprocess.run([sys.executable, "-m", "dvc", "status", "--json"], cwd=repo, capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise DataError(f"dvc status failed in {repo}: {done.stderr.strip()[-2000:]}")
    held = set(_git(["ls-files", "--cached", "--others", "--exclude-standard"], repo).splitlines())
    stale = []
    for stage, changes in json.loads(done.stdout).items():
        for change in changes:
            if isinstance(change, str):  # "changed command", "always changed", ...
                stale.append(f"{stage}: {change}")
                continue
            for kind, paths in change.items():
                for path, status in paths.items():
                    in_git = path in held or any(name.startswith(path + "/") for name in held)
                    if isinstance(status, dict) or in_git or status not in ("deleted", "not in cache"):
                        stale.append(f"{stage}: {kind} {path} {status}")
    return stale


def record(repo: Path, stages=None) -> list[str]:
    """dvc.lock records repo's code for `stages` (names; all if None): each of their dependencies that is
    neither params nor another stage's output (code files and folders) is hashed again; outputs and data
    dependencies keep the hashes the lock has. Refused with what to do, the lock as it was, where a stage's
    command, its params or a data dependency present on disk differ from the lock. Returns the names of the
    stages whose lock entry changed."""
    from dvc.dependency import ParamsDependency
    from dvc.repo import Repo

    with Repo(str(repo)) as dvc, dvc.lock:
        outs = [out.def_path for stage in dvc.index.stages for out in stage.outs]
        is_data = lambda path: any(path == o or path.startswith(o + "/") or o.startswith(path + "/")  # noqa: E731
                                   for o in outs)
        chosen = [s for s in dvc.index.stages if stages is None or s.name in stages]
        if not chosen:
            return []
        before = lock_stages(repo)
        refused = []
        for stage in chosen:
            name = stage.name
            if name not in before:
                refused.append(f"{name}: not in dvc.lock")
                continue
            if stage.cmd != before[name]["cmd"]:
                refused.append(f"{name}: its command changed")
            for dep in stage.deps:
                if isinstance(dep, ParamsDependency):
                    for path, status in dep.workspace_status().items():
                        refused.append(f"{name}: params {path} {status}")
                elif is_data(dep.def_path):
                    if dep.exists and dep.workspace_status():
                        refused.append(f"{name}: data {dep.def_path} changed")
                else:
                    dep.save()
        if refused:
            more = f"; and {len(refused) - 5} more" if len(refused) > 5 else ""
            raise DataError(f"dvc.lock not recorded: {len(refused)} stage(s) compute something other than what the "
                            f"lock records, so they must rerun (`make repro`): " + "; ".join(refused[:5]) + more)
        chosen[0].dvcfile.dump_stages(chosen, update_pipeline=False)
    after = lock_stages(repo)
    return [name for name in after if after[name] != before.get(name)]


def reproduce(copies: dict[str, Path], targets=()) -> None:
    """`dvc repro [targets]` in each copy at once (they use a core each), with a progress bar of the stages
    started on both sides; each one's output in <copy>/../<name>.log."""
    env = {**os.environ, WORKERS_ENV: "1",  # the stages' `python` is this one
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    runs, logs = {}, {name: copy.parent / f"{name}.log" for name, copy in copies.items()}
    for name, copy in copies.items():
        with open(logs[name], "w") as log:
            runs[name] = subprocess.Popen([sys.executable, "-m", "dvc", "repro", *targets], cwd=copy, env=env,
                                          stdout=log, stderr=subprocess.STDOUT)
    total = None if targets else 2 * len(_stage_names(next(iter(copies.values()))))
    with Progress(total=total, desc="tiny runs, both sides", unit="stage") as bar:
        while any(run.poll() is None for run in runs.values()):
            time.sleep(1)
            bar.update(sum(log.read_text(errors="replace").count("Running stage") for log in logs.values()) - bar.n)
    failed = [name for name, run in runs.items() if run.returncode != 0]
    if failed:
        raise DataError(f"the tiny run of {' and '.join(failed)} failed: see {', '.join(str(logs[n]) for n in failed)}")


def _stage_names(repo: Path) -> list[str]:
    from dvc.repo import Repo

    with Repo(str(repo)) as dvc:
        return [stage.name for stage in dvc.index.stages]


def prove(root: Path, base: str, targets=(), overrides=(), keep: Path | None = None) -> list[str]:
    """The tiny profile (with `overrides`) reproduced from `base` and from root's working tree (targets: only
    those stages and what they need), compared; if every compared stage agrees, root's dvc.lock records them (and
    the report, where the whole pipeline ran). Returns the stages recorded; raises DataError naming what
    differs."""
    with tempfile.TemporaryDirectory(prefix="pickbench-prove-", dir=keep) as tmp:
        copies = {"base": Path(tmp) / "base" / "pickbench", "work": Path(tmp) / "work" / "pickbench"}
        revs = {"base": _git(["rev-parse", base], root).strip(), "work": None}  # None: the working tree
        for name, copy in copies.items():
            copy.mkdir(parents=True)
            fresh_copy(root, copy, *overrides, rev=revs[name])
        reproduce(copies, targets)
        differ = differences(copies["base"], copies["work"])
        if differ:
            raise DataError(f"the working tree changes {len(differ)} tiny output(s) against {base}, so its "
                            f"stages must rerun (`make repro`): " + "; ".join(differ[:20]))
        ran = list(lock_stages(copies["work"]))
        return record(root, None if not targets else [s for s in ran if s not in UNCOMPARED])


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.lock", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    proving = commands.add_parser("prove", help="reproduce the tiny profile at BASE and here, compare, record")
    proving.add_argument("base", help="the commit to compare with (e.g. main)")
    commands.add_parser("record", help="record the working tree's code in dvc.lock (no comparison: see prove)")
    args = parser.parse_args(argv)
    try:
        recorded = prove(Path.cwd(), args.base) if args.command == "prove" else record(Path.cwd())
    except DataError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(f"dvc.lock records the working tree's code for {len(recorded)} stage(s)"
          + (f": {', '.join(recorded)}" if recorded else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
