"""`make bench`: speed figures of this machine, into reports/bench.json under this machine's class, and into
reports/bench.md the tables of every class recorded there, after each class's last run against the goals
(goals_table).

The best recipe differs between CPUs (AMX, AVX-512 BF16, plain AVX2), so reports/bench.json keeps the last run
of each machine class (machine_class) side by side; a run replaces only its own class's entry. Everything in
one entry is measured in one run on one machine, because speeds are only compared within a run:
- `machine`: the CPU, the threads torch uses, its native bf16 flags, the torch version;
- `peak`: dense torch.mm of two 2048 x 2048 matrices in fp32, and in bf16 where the CPU has native bf16
  (GFLOP/s, 2 FLOPs per multiply-add), at the start of the run;
- `features.<backbone>`: images/s of the pipeline's own extraction path (backbones.Trunk with params.yaml's
  `features`), its FLOPs per image (FlopCounterMode on the eager fp32 trunk: convolutions and matmuls only),
  the GFLOP/s and the share of the matmul peak that makes, and the same trunk under plain recipes (anchors:
  fp32 in torch's default memory format, bf16 channels_last);
  for a compiled trunk `compile_seconds`, what the pipeline's first call costs above a steady one: building
  its library into an empty cache folder (`build_seconds`, that build timed alone; the run's own folder:
  every process after the first loads it, see `library`). The
  pipeline, the anchors and the matmul peaks are timed in interleaved rounds (see rounds), and the ratios
  (`efficiency`, `speedup_vs_fp32_eager`, `ratio_vs_best_anchor`) are the medians of each round's own: some
  machines' speed swings by a fifth to a half within minutes, and figures timed one after the other put
  the same module at 0.7-1.3x itself and trunks at 130-144 % of a peak taken before them;
  `compiled_by`, how a compiled trunk ran (`library`; runs without it ran torch.compile); and for a compiled
  trunk `library`: its library kept on disk (trunk_cache) against torch.compile, which the pipeline used
  before and which compiles again in every process, as the features stage and guide_pick's
  evaluate workers run it (see trunk_library);
- `swing`: the slowest and fastest matmul peak of all the trunks' rounds, per precision the trunks ran in: how
  far the machine's speed moved during the run (the table warns past SWING_NOTE);
- `render`: images/s of the guide_pick stereo camera and of the cobot_grasp scene (reset + RGB-D render) in
  one process, and through a pool of POOL_WORKERS workers, the two timed in interleaved rounds and
  `pool_speedup` the median of each round's own ratio (see pool_speedup);
- `rollout`: closed-loop guide_pick steps/s (render, pipeline trunk at batch 2, drive; no learned head) per
  backbone; whole guide_pick trials/s of the evaluate stage's own pool (rollout's workers, the pipeline's
  trained POOL_BACKBONE model) with 1 and with POOL_WORKERS workers, in interleaved rounds as the renders;
  cobot_grasp episodes/s through the pool: a scene rendered, then grasped once per head of the evaluation
  (SCENE_YAWS), its physics without its trunk and heads (runs before 2026-12-23 grasped once), with the grasp
  physics it ran (`grasp_physics`, the cobot_grasp_physics section; runs since 2026-12-24);
- `train.cobot_grasp`: the cobot_grasp train stage's own sessions (run_session) of every head variant,
  timed over a few episodes on random maps of the shallowest and the deepest benchmarked trunk, in fp32 and,
  where the CPU has native bf16, in bf16 autocast (train.cobot_grasp.precision): ms an episode
  of each session, and `stage_seconds`, a stage at the params' episodes with its workers sharing the variants
  as the stage does (see cobot_training);
- `profile`: where a stage's time goes, as shares of its wall time (cProfile; see profile_parts): physics
  steps, loading worlds, rendering, kinematics, pybullet's other calls, the trunk and the rest. `features`:
  the features stage's own code over one shard of random pairs through PROFILE_BACKBONE's trunk;
  `cobot_grasp`: the bench's scenes as the evaluate stage's pool workers run them (a render, then one grasp per
  head in the scene rebuilt; the stage's trunk runs batched in its main process, `policy_seconds_per_scene` in
  its metrics); `guide_pick`: the evaluate pool's trials in its workers (needs its model);
- `precision_agreement.<backbone>`: how often the pipeline's trained heads decide the same on bf16 and on fp32
  features of the same demo images (guide_pick's motion; cobot_grasp's grasp, within 2 cm and the same wrist,
  and its greedy cell), and how far bf16 moves the heads' outputs against how far they move between images
  (`<task>_output_shift`); needs the pipeline's models;
- `pipeline`: the floor the last `dvc repro`'s work (the image counts in reports/metrics) would take at this
  run's rates (and at its slowest and fastest rounds' rates, `floor_minutes_spread`), and that repro's stage
  times against it (see pipeline_floor). The stage times only where this
  checkout holds every output dvc.lock records (lock_outputs_missing), since the committed metrics may come
  from another machine; elsewhere only the floor, which needs nothing but the counts. Among the stage times,
  `cobot_train_seconds`: each cobot_grasp train stage's (a backbone's training session, its head variants
  side by side). Since 2026-12-24 also the stage times and the floor of the matrix issue 6 sets its goals for
  alone (`issue_pairs_*`: its "all 14 pairs", ISSUE_PAIRS), without the pairs added since.

Every rate is the median of `--repeats` timed runs after untimed warm-up runs (which also compile; see
warm_up), with the spread [slowest, fastest] under `<key>_spread`; the features' ratios likewise.

    python -m tools.bench [backbone ...] [--repeats N]
"""
from __future__ import annotations

from pickbench.core import schema

REPEATS = 5  # timed runs (rounds) a figure: with 3, ratios swung 0.77-1.11x round to round here
SIZE = 224  # the pipeline's camera size (params.yaml camera.size)
FEW = 4  # images per timed run of the fp32 eager batch-1 anchor: the slowest recipe
STEREO_PAIRS = 8  # guide_pick observe() calls per timed run
POOL_WORKERS = 2
POOL_BACKBONE = "mobilenet_v2"  # whose trained guide_pick model the evaluate pool's trials run
# guide_pick trials per timed run of the evaluate pool. Trials differ in length (1.1-1.5 s on one AVX2 worker),
# and the last one leaves a worker idle: with 8, that tail alone held 2 workers to at most 1.90x one; with 16,
# 1.96x (the stage itself runs 150 trials, where the tail is about 1 %).
POOL_TRIALS = 16
PRECISION_PAIRS = 64  # demo pairs per task whose decisions bf16 and fp32 features must share
SCENES = 8  # cobot scenes per timed run: four per pool worker (with two each, a run was 0.2 s: one blip)
ROLLOUT_STEPS = 6  # guide_pick closed-loop steps per timed run
# A motion cycle that brings the robot back where it started, so every timed run sees the same kind of view.
CYCLE = ("forward", "turn_left", "backward", "turn_right")
# What pybullet's calls do, for the evaluation profiles (profile_parts); every other pybullet call (joint states,
# motor commands, contact and link queries) is `pybullet_other`.
PYBULLET_PARTS = {
    "physics": ("stepSimulation",),
    "rendering": ("getCameraImage",),
    "loading": ("connect", "disconnect", "resetSimulation", "loadURDF", "createCollisionShape", "createVisualShape",
                "createMultiBody", "changeVisualShape", "loadTexture"),
    "kinematics": ("calculateInverseKinematics", "getClosestPoints"),
}
PROFILE_BACKBONE = "resnet50"  # whose features stage is profiled
PROFILE_PAIRS = 128  # random image pairs in the profiled features stage's demo shard: 4 chunks of 32
SCENE_YAWS = (0.0, 45.0, 90.0)  # degrees: a timed or profiled cobot scene's grasps, as the evaluation's three heads
SWING_NOTE = 1.2  # a run whose matmul peak moved more than this (fastest / slowest) gets a warning in its table
OUT = "reports/bench.json"
TABLES = "reports/bench.md"
METRICS = "reports/metrics"
MODELS = "data/models"
LOCK = "dvc.lock"
# The last whole `make test` that passed here: its minutes, tests and machine class (tests/conftest.py writes it).
TESTS_RUN = ".pytest_cache/d/pickbench/make_test.json"
# The pipeline figures that come from the last repro's own stage times, not from this run's rates.
REPRO_KEYS = ("paper_repro_minutes", "stage_minutes", "stage_minutes_total", "head_change_minutes",
              "cobot_train_seconds", "seeds", "issue_pairs_repro_minutes", "missing")
# Issue 6's "all 14 pairs", whose full repro its 30-minute and floor goals are about: the metrics files of the
# seven CNN trunks on the two papers' tasks and of those tasks' demos, by stage.
ISSUE_TASKS = ("guide_pick", "cobot_grasp")
ISSUE_PAIRS = {"demos": ISSUE_TASKS,
               **{stage: tuple(f"{task}-{backbone}" for task in ISSUE_TASKS for backbone in schema.CNN_BACKBONES)
                  for stage in ("features", "train", "evaluate")}}
# Issue 6's goals (a figure at least this, or, for times, at most this), which goals_table holds each class against.
DENSE_TRUNKS = ("resnet50", "resnext50_32x4d", "vgg16", "vgg19")
GOALS = {"ratio_vs_best_anchor": 1.0, "efficiency": 0.85, "amx_resnet50_speedup": 15.0, "pool_speedup": 1.8,
         "amx_repro_minutes": 30.0, "floor_ratio": 1.3, "head_change_minutes": 2.0, "cobot_train_seconds": 60.0,
         "tests_minutes": 12.0, "wall_over_stage_sum": 1.05}  # the last two: issue 44's (make test on the
# developer's machine; a timed make repro's wall time against the sum of its stages' own)
