"""reports/bench.json and reports/bench.md (its goals table first), from the runs of every machine class."""
from __future__ import annotations

from pathlib import Path

from pickbench.core import schema, store
from pickbench.core.errors import DataError
from tools.bench import DENSE_TRUNKS, GOALS, POOL_WORKERS, SWING_NOTE
from tools.bench.timing import peak_line
from tools.bench.training import training_lines
from tools.bench.trunks import roofline


def _speedup(entry: dict) -> str:
    """A pool's speedup, with the spread of its rounds where they were interleaved (runs before 2026-12-18's
    last have none)."""
    spread = entry.get("pool_speedup_spread")
    return f"{entry['pool_speedup']:.2f}x" + (f", rounds {spread[0]:.2f}-{spread[1]:.2f}x" if spread else "")


def _swing_lines(out: dict) -> list[str]:
    """How far the matmul peak moved over the trunks' rounds, with a warning past SWING_NOTE (runs before
    2026-12-18's last did not record it)."""
    lines = []
    for key, (low, high) in out.get("swing", {}).items():
        line = (f"swing: the {key.split('_')[0]} matmul peak ran {low:.0f}-{high:.0f} GFLOP/s over the trunks' "
                f"rounds ({high / low:.2f}x)")
        if high / low > SWING_NOTE:
            line += (f": more than {SWING_NOTE}x, so a figure near its goal (eff, vs best, a pool's speedup) "
                     f"cannot be called from this run")
        lines.append(line)
    return lines


def profile_lines(out: dict) -> list[str]:
    """Where a stage's time goes (out["profile"]: features, then each task's evaluation by name, as
    reports/bench.json keeps them): the parts of at least half a percent, largest first."""
    lines = []
    for key, p in sorted(out.get("profile", {}).items(), key=lambda kv: (kv[0] != "features", kv[0])):
        parts = sorted(((share, part) for part, share in p["shares"].items() if share >= 0.005), reverse=True)
        where = "features stage" if key == "features" else f"{key} evaluate, in a pool worker"
        lines.append(f"time: {where}, {p['what']}: {p['seconds_per_run']:.2f} s ("
                     + ", ".join(f"{part} {share:.0%}" for share, part in parts) + ")")
    return lines


def library_lines(out: dict) -> list[str]:
    """Each compiled trunk's library kept on disk against torch.compile (runs before 2026-12-21's have none)."""
    lines = []
    for name, f in by_backbone(out["features"]):
        if "library" in f:
            lines.append(f"library: {name} " + "; ".join(
                f"{setting} (batch {s['batch_size']}, {s['threads']} thread{'s' * (s['threads'] > 1)}) built in "
                f"{s['build_seconds']:.0f} s, loads in {s['load_seconds'] * 1000:.0f} ms (torch.compile "
                f"{s['compile_seconds']:.0f} s in every process), {s['ratio_vs_compiled']:.2f}x its speed"
                + ("" if s["identical"] else ", MAPS DIFFER")
                for setting, s in sorted(f["library"].items(), key=lambda item: item[0] != "features")))
    return lines


def by_backbone(entries: dict) -> list[tuple[str, dict]]:
    """`entries` keyed by backbone in params.yaml's order (guide_pick's paper's three first), where
    reports/bench.json keeps its keys sorted by name."""
    order = {name: i for i, name in enumerate(schema.CNN_BACKBONES)}
    return sorted(entries.items(), key=lambda item: (order.get(item[0], len(order)), item[0]))


def run_table(out: dict) -> str:
    def num(value):
        return "-" if value is None else f"{value:.1f}"

    rows = [peak_line(out), *_swing_lines(out),
            f"{'backbone':<16}{'img/s':>8}{'prec':>6}{'bat':>4}{'GF/img':>8}{'GF/s':>8}{'eff':>6}{'peak':>6}{'fp32b1':>8}{'fp32bat':>8}"
            f"{'bf16bat':>8}{'compfrz':>8}{'vs b1':>7}{'vs best':>8}{'steps/s':>8}{'comp s':>7}"]
    for name, f in by_backbone(out["features"]):
        a = f["anchors"]
        frozen = a.get("bf16_compiled_frozen_images_per_second") or a.get("fp32_compiled_frozen_images_per_second")
        # Runs before the per-trunk peak held eff against the opening peak on the table's first line.
        trunk_peak = f"{roofline(f['peak'], f['precision']):.0f}" if "peak" in f else "-"
        rows.append(f"{name:<16}{f['images_per_second']:>8.1f}{f['precision']:>6}{f['batch_size']:>4}{f['gflops_per_image']:>8.2f}{f['gflops']:>8.0f}"
                    f"{f['efficiency']:>6.0%}{trunk_peak:>6}{num(a['fp32_eager_images_per_second']):>8}"
                    f"{num(a['fp32_eager_batched_images_per_second']):>8}"
                    f"{num(a['bf16_eager_batched_images_per_second']):>8}{num(frozen):>8}"
                    f"{f['speedup_vs_fp32_eager']:>6.1f}x{f['ratio_vs_best_anchor']:>7.2f}x"
                    f"{out['rollout']['guide_pick'][name]['steps_per_second']:>8.2f}"
                    f"{num(f.get('compile_seconds')) if f.get('compiled') else '-':>7}")
    rows += library_lines(out)
    r = out["render"]
    rows.append(f"render: guide_pick {r['guide_pick']['images_per_second']:.1f} images/s, pool of {POOL_WORKERS} "
                f"{r['guide_pick']['pool_images_per_second']:.1f} ({_speedup(r['guide_pick'])}); cobot_grasp "
                f"{r['cobot_grasp']['images_per_second']:.1f} images/s, pool of {POOL_WORKERS} "
                f"{r['cobot_grasp']['pool_images_per_second']:.1f} ({_speedup(r['cobot_grasp'])})")
    c = out["rollout"]["cobot_grasp"]
    physics = c.get("grasp_physics")  # runs since 2026-12-24
    rows.append(f"rollout: cobot_grasp {c['episodes_per_second']:.2f} episodes/s" + (
        f" (grasps at {physics['solver_iterations']} solver iterations, moves of "
        + ", ".join(f"{k} {physics[k]:g}" for k in physics if k != "solver_iterations") + " s)" if physics else ""))
    g = out["rollout"].get("guide_pick_pool")
    if g:
        rows.append(f"rollout: guide_pick evaluate ({g['backbone']}) {g['trials_per_second']:.2f} trials/s in 1 worker, "
                    f"{g['pool_trials_per_second']:.2f} in {g['pool_workers']} ({_speedup(g)})")
    rows += profile_lines(out)
    rows += training_lines(out)
    for name, a in out.get("precision_agreement", {}).items():
        rows.append(f"precision: {name} bf16 vs fp32 on {a.get('guide_pick_pairs', a['pairs'])} and "
                    f"{a.get('cobot_grasp_pairs', a['pairs'])} demo pairs: guide_pick motion "
                    f"{a['guide_pick_motion']:.1%}, cobot_grasp grasp {a['cobot_grasp_grasp']:.1%} "
                    f"(greedy cell {a['cobot_grasp_cell']:.1%})" + (
                        f"; features {a['guide_pick_feature_difference']:.3f} and {a['cobot_grasp_feature_difference']:.3f} "
                        f"spreads apart" if "guide_pick_feature_difference" in a else "") + (
                        f"; heads' outputs moved {a['guide_pick_output_shift']:.3f} and "
                        f"{a['cobot_grasp_output_shift']:.3f} spreads" if "guide_pick_output_shift" in a else ""))
    p = out.get("pipeline")
    if p:
        source = f" ({p['paper_repro_source']})" if "paper_repro_source" in p else ""
        repro = f"last repro {p['paper_repro_minutes']:.1f} min{source}, " if "paper_repro_minutes" in p else ""
        split = (f"features {p['floor_features_minutes']:.1f} + renders {p['floor_render_minutes']:.1f}; "
                 if "floor_features_minutes" in p else "")
        seconds = f"missing seconds: {', '.join(p['missing']) or 'none'}; " if "missing" in p else ""
        rounds = (f"{p['floor_minutes_spread'][0]:.1f}-{p['floor_minutes_spread'][1]:.1f} at the fastest and "
                  f"slowest rounds' rates; " if "floor_minutes_spread" in p else "")
        rows.append(f"pipeline: {repro}floor at these rates {p['floor_minutes']:.1f} min ({rounds}{split}{seconds}"
                    f"not benchmarked: {', '.join(p['unmeasured']) or 'none'})")
        if "issue_pairs_floor_minutes" in p:
            repro = (f"last repro {p['issue_pairs_repro_minutes']:.1f} min, " if "issue_pairs_repro_minutes" in p
                     else "")
            rows.append(f"pipeline, the issue's 14 pairs (the seven CNN trunks on guide_pick and cobot_grasp, with "
                        f"their demos): {repro}floor {p['issue_pairs_floor_minutes']:.1f} min")
        if "stage_minutes" in p:
            rows.append("pipeline minutes by stage: " + "; ".join(
                f"{stage} {sum(tasks.values()):.1f} (" + ", ".join(f"{t} {m:.1f}" for t, m in tasks.items()) + ")"
                for stage, tasks in p["stage_minutes"].items()))
        if "head_change_minutes" in p:
            rows.append("head-only change reruns: " + ", ".join(f"train.{k} {v:.1f} min"
                                                              for k, v in p["head_change_minutes"].items()))
        if p.get("cobot_train_seconds"):
            rows.append(f"cobot_grasp training: {_range(p['cobot_train_seconds'], ' s', 0, 'highest')} a backbone "
                        f"(its head variants side by side)")
    return "\n".join(rows)


def bench_runs(path) -> dict:
    """The runs the bench file at `path` holds, {machine class: run} ({} where there is no file yet)."""
    path = Path(path)
    runs = store.read_json(path, "bench results") if path.exists() else {}
    if (not isinstance(runs, dict) or "machine" in runs
            or not all(isinstance(v, dict) and "machine" in v for v in runs.values())):
        raise DataError(f"{path} is not a bench file of runs keyed by machine class; move it aside")
    return runs


def record(path, run: dict) -> dict:
    """Put `run` into the bench file under its machine class, keeping the other classes' last runs; returns
    them all, read back from the file."""
    runs = bench_runs(path)
    runs[run["machine"]["class"]] = run
    store.write_json(path, runs)
    # As the file holds them (its keys sorted), so that reports/bench.md reads the same whichever run wrote it.
    return store.read_json(path, "bench results")
LEGEND = """img/s: the pipeline's extraction (params.yaml's `features`: on this class, the precision in `prec`,
channels_last, compiled with frozen weights, at the trunk batch in `bat`); GF/img: FLOPs per image; eff: GFLOP/s over the matmul
peak of that precision (peak, GFLOP/s); then the plain recipes (fp32 eager batch 1, fp32 batched, bf16 autocast batched
where the CPU has native bf16, the best of them compiled and frozen), the speedup over fp32 eager batch 1 and
the ratio to the best plain recipe; steps/s: guide_pick's closed loop without the learned head; comp s: the
seconds the pipeline's first call spends compiling its trunk: building its library into an empty cache where
bench.json's entry says `compiled_by: library` (later processes load it: the library line), else torch.compile,
which every process that runs it paid (inductor keeps no graph with frozen weights on disk). Runs with a comp s figure time the pipeline, its plain recipes and the peaks in interleaved rounds, and eff, vs b1 and
vs best are medians of each round's own ratios; runs without it timed them one after the other, with the
peak right after the trunk ("-": against the run's opening peak on the first line). swing: the slowest and
fastest matmul peak over the trunks' rounds. library: a compiled trunk kept on disk (pickbench/vision/trunk_cache.py,
the pipeline's where `compiled_by` says so) as the features stage and guide_pick's evaluate workers run it: its build
and load, torch.compile's compile in every process, and its speed against torch.compile in interleaved rounds.
A pool's speedup with "rounds" is the median of interleaved rounds' own ratios (one process, then the pool, each
round); without, the two were timed one after the other. training: the cobot_grasp train stage's own sessions of
each head variant, timed over a few episodes on random maps of the shallowest and deepest trunk, scaled to a
stage (runs before 2026-12-22 have none). The plain fp32 recipes run the trunk in torch's default memory format,
as a user first would (runs before 2026-12-23: channels_last, as the pipeline). rollout cobot_grasp: an
evaluation scene's physics, a render, then one grasp per head in the scene rebuilt (runs before 2026-12-23: one
grasp). pipeline: the floor at these rates, with its range at the fastest and slowest rounds' rates where given."""


def tables(runs: dict) -> str:
    """reports/bench.md: each machine class's last run against the goals (goals_table), then as the table
    `make bench` prints."""
    lines = ["# Speed, by machine class", "",
             "Written by `make bench` (tools/bench/) from reports/bench.json: the last run on each class of CPU. "
             "Speeds compare only within one run.", "", "## Against the goals", "",
             '"-": not measured in that run.', "", goals_table(runs), ""]
    for name, run in sorted(runs.items()):
        m = run["machine"]
        lines += [f"## {name}: {m['cpu']}, {m['threads']} threads, torch {m['torch']}, {run.get('date', 'undated')}",
                  "", "```", run_table(run), "```", ""]
        if "pipeline_note" in run:
            lines += [f"pipeline: {run['pipeline_note']}.", ""]
        lines += [f"Note: {note}" for note in run.get("notes", [])] + ([""] if run.get("notes") else [])
    return "\n".join(lines + [LEGEND, ""])


def _verdict(value: float, goal: float, at_most: bool = False) -> str:
    return "met" if (value <= goal if at_most else value >= goal) else "not met"


def _range(values: dict, unit: str, digits: int, named: str) -> str:
    """'low-high<unit> (<named> <its key>)', named 'lowest' or 'highest'."""
    low, high = min(values, key=values.get), max(values, key=values.get)
    return (f"{values[low]:.{digits}f}-{values[high]:.{digits}f}{unit} "
            f"({named} {low if named == 'lowest' else high})")


def goal_cells(run: dict) -> list[str]:
    """One machine class's column of the goals table (goals_table), from its last run."""
    m, f, p = run["machine"], run["features"], run.get("pipeline", {})
    amx = m["class"] == "amx"
    swing = "; ".join(f"{high / low:.2f}x ({key.split('_')[0]})"
                      + (f", past {SWING_NOTE}x" if high / low > SWING_NOTE else "")
                      for key, (low, high) in run.get("swing", {}).items()) or "-"
    ratios = {n: e["ratio_vs_best_anchor"] for n, e in f.items()}
    ratio = (f"{_verdict(min(ratios.values()), GOALS['ratio_vs_best_anchor'])}: "
             f"{_range(ratios, 'x', 2, 'lowest')}")
    dense = {n: f[n]["efficiency"] for n in DENSE_TRUNKS if n in f}
    efficiency = (f"{_verdict(min(dense.values()), GOALS['efficiency'])}: "
                  + ", ".join(f"{n} {v:.1%}" for n, v in dense.items())) if dense else "-"
    speedup = f["resnet50"]["speedup_vs_fp32_eager"] if "resnet50" in f else None
    resnet = ("-" if speedup is None else
              f"{_verdict(speedup, GOALS['amx_resnet50_speedup'])}: {speedup:.1f}x" if amx else
              f"{speedup:.1f}x (not a goal on this class)")
    pools = {"render guide_pick": run["render"]["guide_pick"]["pool_speedup"],
             "render cobot_grasp": run["render"]["cobot_grasp"]["pool_speedup"]}
    if "guide_pick_pool" in run["rollout"]:
        g = run["rollout"]["guide_pick_pool"]
        pools[f"guide_pick evaluate ({g['trials']} trials)"] = g["pool_speedup"]
    pool = (f"{_verdict(min(pools.values()), GOALS['pool_speedup'])}: "
            + ", ".join(f"{k} {v:.2f}x" for k, v in pools.items()))
    floor = f"floor {p['floor_minutes']:.1f} min" if "floor_minutes" in p else "no floor"
    if "floor_minutes_spread" in p:
        floor += f", {p['floor_minutes_spread'][0]:.1f}-{p['floor_minutes_spread'][1]:.1f} over the rounds"
    # The issue's 14 pairs beside the whole matrix, where the run recorded them.
    issue_floor = (f"; the issue's 14 pairs' floor {p['issue_pairs_floor_minutes']:.1f} min"
                   if "issue_pairs_floor_minutes" in p else "")
    if "paper_repro_minutes" in p:
        minutes = p["paper_repro_minutes"]
        repro = (f"{_verdict(minutes, GOALS['amx_repro_minutes'], True)}: {minutes:.1f} min" if amx else
                 f"{minutes:.1f} min (not a goal on this class)")
        if "wall_over_stage_sum" in p:  # a timed make repro (pipeline_entry)
            repro += (f", make repro's wall time, {p['paper_repro_timed']['calls']} calls; wall "
                      f"{_verdict(p['wall_over_stage_sum'], GOALS['wall_over_stage_sum'], True)}: "
                      f"{p['wall_over_stage_sum']:.2f}x the stage sum")
        elif "paper_repro_source" in p:
            repro += f" ({p['paper_repro_source']})"
        to_floor = (f"{_verdict(minutes / p['floor_minutes'], GOALS['floor_ratio'], True)}: "
                    f"{minutes / p['floor_minutes']:.2f}x ({floor})")
        if "issue_pairs_repro_minutes" in p:
            issue = p["issue_pairs_repro_minutes"]
            repro += (f"; the issue's 14 pairs {_verdict(issue, GOALS['amx_repro_minutes'], True)}: "
                      if amx else "; the issue's 14 pairs ") + f"{issue:.1f} min"
            issue_ratio = issue / p["issue_pairs_floor_minutes"]
            to_floor += (f"; the issue's 14 pairs {_verdict(issue_ratio, GOALS['floor_ratio'], True)}: "
                         f"{issue_ratio:.2f}x "
                         f"(floor {p['issue_pairs_floor_minutes']:.1f} min)")
    else:
        repro, to_floor = "-", f"- ({floor}{issue_floor})"
    heads = p.get("head_change_minutes")
    head = (f"{_verdict(max(heads.values()), GOALS['head_change_minutes'], True)}: "
            + ", ".join(f"train.{k} {v:.1f} min" for k, v in heads.items())) if heads else "-"
    cobot = p.get("cobot_train_seconds")
    train = (f"{_verdict(max(cobot.values()), GOALS['cobot_train_seconds'], True)}: "
             f"{_range(cobot, ' s', 0, 'highest')}") if cobot else "-"
    sessions = run.get("train", {}).get("cobot_grasp")
    if sessions:  # what this run's timed sessions put a stage at (cobot_training), in each precision
        by_precision = {}
        for r in sessions["runs"]:
            by_precision.setdefault(r["precision"], {})[r["backbone"]] = r["stage_seconds"]
        train += " (this run's timed sessions: " + ", ".join(
            ("fp32" if precision == "fp32" else f"{precision} autocast")
            + f" {_range(stages, ' s', 0, 'highest')}" for precision, stages in by_precision.items()) + ")"
    tests = run.get("tests")
    make_test = (f"{_verdict(tests['minutes'], GOALS['tests_minutes'], True)}: {tests['minutes']:.1f} min, "
                 f"{tests['tests']} tests, {tests['date']}") if tests else "-"
    return [f"{m['cpu']}, {run.get('date', 'undated')}", swing, ratio, efficiency, resnet, pool, repro,
            to_floor, head, train, make_test]


def goals_table(runs: dict) -> str:
    """bench.md's first table: each machine class's last run (reports/bench.json) against issue 6's goals and issue
    44's make test (GOALS), every cell from that run's entry; "-" where the entry lacks the figure (a run from
    before the bench recorded it, or the last repro's stage times where they are another machine's:
    pipeline_entry), beside which the cobot training cell gives what the run's timed sessions put a stage at
    (cobot_training)."""
    goals = ["machine, date",
             f"the matmul peak's swing over the trunks' rounds (past {SWING_NOTE}x, a figure near its goal cannot "
             f"be called from the run)",
             f"every trunk's `ratio_vs_best_anchor` at least {GOALS['ratio_vs_best_anchor']}",
             f"`efficiency` of {', '.join(DENSE_TRUNKS)} at least {GOALS['efficiency']}",
             f"resnet50's `speedup_vs_fp32_eager` at least {GOALS['amx_resnet50_speedup']:.0f}x (AMX)",
             f"every pool's `pool_speedup` at least {GOALS['pool_speedup']}x",
             f"`paper_repro_minutes` at most {GOALS['amx_repro_minutes']:.0f} (AMX)",
             f"`paper_repro_minutes` at most {GOALS['floor_ratio']}x `floor_minutes`",
             f"`head_change_minutes` at most {GOALS['head_change_minutes']:.0f}",
             f"`cobot_train_seconds` at most {GOALS['cobot_train_seconds']:.0f} a backbone",
             f"`make test` at most {GOALS['tests_minutes']:.0f} minutes"]
    names = sorted(runs)
    columns = [goal_cells(runs[name]) for name in names]
    lines = ["| goal | " + " | ".join(f"`{name}`" for name in names) + " |", "|---" * (len(names) + 1) + "|"]
    lines += ["| " + " | ".join([goal, *(column[i] for column in columns)]) + " |" for i, goal in enumerate(goals)]
    return "\n".join(lines)
