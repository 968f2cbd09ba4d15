"""The last repro's stage times against the floor its work would take at this run's rates."""
from __future__ import annotations

import json
from pathlib import Path

import yaml

from pickbench.core import store
from pickbench.core.errors import DataError
from pickbench.tasks import FAMILY
from tools import repro
from tools.bench import ISSUE_PAIRS, METRICS, REPRO_KEYS, TESTS_RUN


def read_metrics(folder: Path) -> dict[str, dict]:
    return {path.stem: store.read_json(path, "stage metrics") for path in sorted(folder.glob("*.json"))}


def _work(stages: dict[str, dict], image_rates: dict) -> dict:
    """What pipeline_floor sums over the metrics files `stages` ({stage: {name: metrics}}): their stage seconds,
    the features images of the backbones in image_rates ({file: (backbone, images)}) and the rendered images of
    each kind (see pipeline_floor)."""
    guide_images = 2 * stages["demos"].get("guide_pick", {}).get("samples", 0)
    cobot_images = 2 * sum(m.get("episodes", 0) for task, m in stages["demos"].items() if task != "guide_pick")
    for name, metrics in stages["evaluate"].items():
        if name.startswith("guide_pick-"):
            guide_images += 2 * metrics["trials"] * (metrics["steps_mean"] + 1)
        else:
            cobot_images += 2 * metrics["trials"]
    seconds = sum(float(m["seconds"]) for files in stages.values() for m in files.values() if "seconds" in m)
    return {"seconds": seconds,
            "features_images": {name: (name.split("-", 1)[1], 2 * m["samples"])
                                for name, m in stages["features"].items() if name.split("-", 1)[1] in image_rates},
            "guide_images": guide_images, "cobot_images": cobot_images}


def pipeline_floor(metrics_dir, image_rates: dict, guide_pick_images_per_second: float,
                   cobot_images_per_second: float, spread_rates: tuple = ()) -> dict | None:
    """The last `dvc repro` (its metrics files) against this run's rates; None where there are no metrics.

    paper_repro_minutes = (sum of the top-level "seconds" of every demos, features, train and evaluate
    metrics file) / 60; files without "seconds" are listed under `missing` (they add nothing).
    stage_minutes = the same sum by stage and task ({stage: {task: minutes}}): where the time goes;
    stage_minutes_total its sum (pipeline_entry makes paper_repro_minutes the wall time of a timed make repro).
    head_change_minutes = per train section (guide_pick; cobot_grasp, read by both cobot variants), the same sum over
    the train and evaluate files of the tasks that read it: what a head-only change reruns.
    cobot_train_seconds = {task-backbone: seconds} of the cobot_grasp family's train files.
    seeds = the training seeds of the train files (train.seeds), where every file has the same; [] for files from
    before training seeds (one training a pair); "mixed" where they differ.
    issue_pairs_repro_minutes and issue_pairs_floor_minutes = paper_repro_minutes and floor_minutes over the
    matrix issue 6 sets its goals for, "all 14 pairs" (ISSUE_PAIRS: the seven CNN trunks on guide_pick and
    cobot_grasp, with those two tasks' demos), without the pairs added since (the pixels control and
    cobot_grasp_hard).

    floor_minutes = (features + renders) / 60, where
      features = sum over features/<task>-<backbone>.json of samples * 2 images / images_per_second of that
                 backbone here (backbones not benchmarked in this run, the pixels control among them, are
                 listed under `unmeasured`);
      renders  = (both at the pools' rates: demos and evaluate render in worker pools)
                 guide_pick images / guide_pick_images_per_second, with guide_pick images =
                 demos samples * 2 + sum over its evaluate files of trials * (steps_mean + 1) * 2 (a stereo
                 pair per step and one at the stop);
               + cobot images / cobot_images_per_second, with cobot images = (demos episodes + sum over its
                 evaluate files of trials) * 2.
    features_images counts the images of the measured features files only, as the floor does.
    The floor leaves out physics, training and the evaluate stage's trunk passes: a lower bound on the work.
    floor_minutes_spread = the floor at each of `spread_rates`, (image_rates, guide_pick, cobot) rates as the
    first three arguments (make bench's fastest and slowest rounds: see run_rates), where given.
    """
    root = Path(metrics_dir)
    if not root.is_dir():
        return None
    stages = {stage: read_metrics(root / stage) for stage in ("demos", "features", "train", "evaluate")}
    missing, by_stage = [], {stage: {} for stage in stages}
    for stage, files in stages.items():
        for name, metrics in files.items():
            if "seconds" in metrics:
                task = name.split("-", 1)[0]
                by_stage[stage][task] = by_stage[stage].get(task, 0.0) + float(metrics["seconds"]) / 60
            else:
                missing.append(f"{stage}/{name}")
    everything = _work(stages, image_rates)
    issue = _work({stage: {name: m for name, m in files.items() if name in ISSUE_PAIRS[stage]}
                   for stage, files in stages.items()}, image_rates)
    unmeasured = [f"features/{name}" for name in stages["features"] if name not in everything["features_images"]]

    def floor_seconds(rates: dict, guide_rate: float, cobot_rate: float, work: dict = everything
                      ) -> tuple[float, float]:
        """(features, renders) seconds of the work's images at these rates."""
        return (sum(images / rates[backbone] for backbone, images in work["features_images"].values()),
                work["guide_images"] / guide_rate + work["cobot_images"] / cobot_rate)

    features_s, renders_s = floor_seconds(image_rates, guide_pick_images_per_second, cobot_images_per_second)
    # What a head-only change (train.<family>) reruns: the train and evaluate stages of every task that reads it
    # (train.cobot_grasp: cobot_grasp's and cobot_grasp_hard's).
    head_change = {family: sum(float(m.get("seconds", 0.0)) for stage in ("train", "evaluate")
                               for name, m in stages[stage].items()
                               if FAMILY.get(name.split("-", 1)[0]) == family) / 60
                   for family in dict.fromkeys(FAMILY.values())}
    cobot_train = {name: float(m["seconds"]) for name, m in stages["train"].items()
                   if FAMILY.get(name.split("-", 1)[0]) == "cobot_grasp" and "seconds" in m}
    trained = {tuple(m.get("seeds", ())) for m in stages["train"].values()}
    seeds = list(next(iter(trained))) if len(trained) == 1 else "mixed" if trained else []
    spread = ({"floor_minutes_spread": [sum(floor_seconds(*rates)) / 60 for rates in spread_rates]}
              if spread_rates else {})
    issue_floor = sum(floor_seconds(image_rates, guide_pick_images_per_second, cobot_images_per_second, issue))
    return {"paper_repro_minutes": everything["seconds"] / 60, "stage_minutes": by_stage,
            "stage_minutes_total": sum(sum(tasks.values()) for tasks in by_stage.values()),
            "head_change_minutes": head_change, "cobot_train_seconds": cobot_train, "seeds": seeds,
            "issue_pairs_repro_minutes": issue["seconds"] / 60, "issue_pairs_floor_minutes": issue_floor / 60,
            "floor_minutes": (features_s + renders_s) / 60,
            "floor_features_minutes": features_s / 60, "floor_render_minutes": renders_s / 60,
            "features_images": sum(images for _, images in everything["features_images"].values()), **spread,
            "guide_pick_render_images": everything["guide_images"], "cobot_render_images": everything["cobot_images"],
            "missing": missing, "unmeasured": unmeasured, "source": "reports/metrics (the last dvc repro)"}


def run_rates(out: dict, which: str) -> tuple[dict, float, float]:
    """A run's image rates as pipeline_floor takes them: each figure's median (which="median"), or its slowest
    or fastest round ("slowest", "fastest")."""
    def pick(entry: dict, key: str) -> float:
        return entry[key] if which == "median" else entry[f"{key}_spread"][("slowest", "fastest").index(which)]

    return ({n: pick(f, "images_per_second") for n, f in out["features"].items()},
            pick(out["render"]["guide_pick"], "pool_images_per_second"),
            pick(out["render"]["cobot_grasp"], "pool_images_per_second"))


def lock_outputs_missing(lock) -> list[str]:
    """The outputs `lock` (dvc.lock) records that are not in this checkout, in its order. None missing means
    this checkout ran the repro whose stage times reports/metrics holds (or pulled its outputs: the one case
    this cannot tell apart); a fresh clone, or a partial rerun of a few stages, misses some."""
    if not Path(lock).exists():
        raise DataError(f"{lock} is missing; restore it from git (git checkout {lock})")
    try:
        data = yaml.safe_load(Path(lock).read_text())
    except yaml.YAMLError as error:
        raise DataError(f"{lock} is not valid YAML ({error}); restore it from git") from None
    stages = data.get("stages", {}) if isinstance(data, dict) else {}
    return [out["path"] for stage in stages.values() for out in stage.get("outs", [])
            if not Path(out["path"]).exists()]


def pipeline_entry(pipeline: dict, lock, machine_class: str, runs: list[dict] | None = None
                   ) -> tuple[dict, str | None]:
    """`pipeline` (pipeline_floor's) as this run can stand by it, and a note where it cannot: whole where this
    checkout holds every output `lock` records, else the floor alone, as the stage times may be another
    machine's. paper_repro_minutes is the wall time of the `make repro` calls that left this lock on this
    machine class (tools/repro.py's records, `runs`: RUNS where not given), with `paper_repro_timed` saying how
    it was timed and `wall_over_stage_sum` its ratio to the stages' own time; without such calls it stays the
    stages' own seconds summed (`paper_repro_source` says which)."""
    missing = lock_outputs_missing(lock)
    if missing:
        return ({k: v for k, v in pipeline.items() if k not in REPRO_KEYS},
                f"{len(missing)} of the outputs in {lock} are not in this checkout ({missing[0]} among them): the "
                f"stage times in {METRICS} come from whichever machine ran the last repro, so only the floor is "
                f"given, that repro's image counts at this run's rates")
    timed = repro.timed_repro(repro.read_runs() if runs is None else runs, repro.lock_md5(Path(lock)))
    if timed is None or timed["class"] != machine_class or not pipeline["stage_minutes_total"]:
        return (pipeline | {"paper_repro_source": "the stages' own seconds summed"},
                f"no `make repro` on this machine class that started from nothing left this {lock} "
                f"(tools/repro.py times one), so "
                f"paper_repro_minutes is the stages' own seconds summed, not a wall time")
    return (pipeline | {"paper_repro_minutes": timed["minutes"], "paper_repro_timed": timed,
                        "paper_repro_source": f"make repro's wall time ({timed['calls']} calls from "
                                              f"{timed['start']}, {timed['profile']} profile)",
                        "wall_over_stage_sum": timed["minutes"] / pipeline["stage_minutes_total"]}, None)


def write_make_test(path, minutes: float, tests: int) -> None:
    """The record of a whole make test that passed on this machine, which last_make_test reads."""
    import time

    from pickbench.core import machine

    record = {"minutes": round(minutes, 2), "tests": tests, "date": time.strftime("%Y-%m-%d"),
              "class": machine.machine_class(machine.cpu()[1])}
    store.write_json(path, record)


def last_make_test(machine_class: str, path=TESTS_RUN) -> dict | None:
    """{minutes, tests, date} of the last whole make test that passed on this checkout (tests/conftest.py
    records it), where it ran on a machine of this class; None where there is none."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        entry = {key: record[key] for key in ("minutes", "tests", "date")}
        same_class = record["class"] == machine_class
    except (ValueError, KeyError, TypeError):
        raise DataError(f"{path} is not the record of a make test that tests/conftest.py writes; delete it, or "
                        f"run make test again to write it") from None
    return entry if same_class else None
