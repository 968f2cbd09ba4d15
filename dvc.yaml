# The pipeline, in the order data flows: check_params -> demos -> features -> train -> evaluate -> report.
# A stage depends on its entry point, the shared folders it imports and its task family's folder under
# pickbench/tasks/ (tests/test_dvc_deps.py checks that these cover every module it imports), and on only the
# params it reads, so that a change reruns only its branch. A pair is a task and a backbone: adding a backbone
# to a task is one line in `pairs`. A pair's train and evaluate stages handle all of its training seeds
# (train.seeds), each seed's heads on trials of their own. Per family: `grasp` is the params section of how the demos' and the
# evaluations' grasps are carried out; x, y are the learning curves' columns; trial_x, trial_y the per-trial
# plot's (the committed primary head's outcomes: vars cannot read params.yaml).
vars:
  - families:
      guide_pick: &guide_pick {family: guide_pick, grasp: guide_pick, x: epoch, y: held_out_loss,
                               trial_x: distance, trial_y: outcome_projection}
      cobot_grasp: &cobot_grasp {family: cobot_grasp, grasp: cobot_grasp_physics, x: episode, y: accuracy,
                                 trial_x: object_set, trial_y: projection-rotation_outcome}
  - tasks:
      guide_pick: {task: guide_pick, <<: *guide_pick}
      cobot_grasp: {task: cobot_grasp, <<: *cobot_grasp}
      cobot_grasp_hard: {task: cobot_grasp_hard, <<: *cobot_grasp}
  - pairs:
      guide_pick-resnet50: {task: guide_pick, backbone: resnet50, <<: *guide_pick}
      guide_pick-vgg16: {task: guide_pick, backbone: vgg16, <<: *guide_pick}
      guide_pick-vgg19: {task: guide_pick, backbone: vgg19, <<: *guide_pick}
      guide_pick-densenet121: {task: guide_pick, backbone: densenet121, <<: *guide_pick}
      guide_pick-resnext50_32x4d: {task: guide_pick, backbone: resnext50_32x4d, <<: *guide_pick}
      guide_pick-mobilenet_v2: {task: guide_pick, backbone: mobilenet_v2, <<: *guide_pick}
      guide_pick-mnasnet1_0: {task: guide_pick, backbone: mnasnet1_0, <<: *guide_pick}
      guide_pick-pixels: {task: guide_pick, backbone: pixels, <<: *guide_pick}
      cobot_grasp-resnet50: {task: cobot_grasp, backbone: resnet50, <<: *cobot_grasp}
      cobot_grasp-vgg16: {task: cobot_grasp, backbone: vgg16, <<: *cobot_grasp}
      cobot_grasp-vgg19: {task: cobot_grasp, backbone: vgg19, <<: *cobot_grasp}
      cobot_grasp-densenet121: {task: cobot_grasp, backbone: densenet121, <<: *cobot_grasp}
      cobot_grasp-resnext50_32x4d: {task: cobot_grasp, backbone: resnext50_32x4d, <<: *cobot_grasp}
      cobot_grasp-mobilenet_v2: {task: cobot_grasp, backbone: mobilenet_v2, <<: *cobot_grasp}
      cobot_grasp-mnasnet1_0: {task: cobot_grasp, backbone: mnasnet1_0, <<: *cobot_grasp}
      cobot_grasp-pixels: {task: cobot_grasp, backbone: pixels, <<: *cobot_grasp}
      cobot_grasp_hard-resnet50: {task: cobot_grasp_hard, backbone: resnet50, <<: *cobot_grasp}
      cobot_grasp_hard-vgg16: {task: cobot_grasp_hard, backbone: vgg16, <<: *cobot_grasp}
      cobot_grasp_hard-vgg19: {task: cobot_grasp_hard, backbone: vgg19, <<: *cobot_grasp}
      cobot_grasp_hard-densenet121: {task: cobot_grasp_hard, backbone: densenet121, <<: *cobot_grasp}
      cobot_grasp_hard-resnext50_32x4d: {task: cobot_grasp_hard, backbone: resnext50_32x4d, <<: *cobot_grasp}
      cobot_grasp_hard-mobilenet_v2: {task: cobot_grasp_hard, backbone: mobilenet_v2, <<: *cobot_grasp}
      cobot_grasp_hard-mnasnet1_0: {task: cobot_grasp_hard, backbone: mnasnet1_0, <<: *cobot_grasp}
      cobot_grasp_hard-pixels: {task: cobot_grasp_hard, backbone: pixels, <<: *cobot_grasp}

stages:
  check_params:  # every param checked first; its output never changes, so it reruns nothing downstream
    cmd: python -m stages.check_params
    deps: [stages/check_params.py, stages/_main.py, pickbench/core, pickbench/sim, pickbench/tasks/__init__.py,
           pickbench/tasks/cobot_grasp]
    params: [seed, profile, guide_pick, cobot_grasp, cobot_grasp_hard, cobot_grasp_physics, demos, features,
             train, evaluate, report, backbones]
    outs: [data/params_checked.txt]

  demos:
    foreach: ${tasks}
    do:
      cmd: python -m stages.demos ${item.task}
      deps: [data/params_checked.txt, stages/demos.py, stages/_main.py, pickbench/core, pickbench/sim,
             pickbench/tasks/__init__.py, "pickbench/tasks/${item.family}"]
      params: [seed, "${item.task}", "demos.${item.family}", "${item.grasp}"]
      outs:  # a stage's own metrics file is an output: its timings would make `dvc metrics diff` never quiet
      - data/demos/${item.task}
      - reports/metrics/demos/${item.task}.json: {cache: false}

  features:
    foreach: ${pairs}
    do:
      cmd: python -m stages.features ${item.task} ${item.backbone}
      deps: [data/params_checked.txt, stages/features.py, stages/_main.py, pickbench/core, pickbench/vision,
             pickbench/tasks/__init__.py, "data/demos/${item.task}"]
      params: [seed, features, "backbones.${item.backbone}"]
      outs:
      - data/features/${item.task}/${item.backbone}
      - reports/metrics/features/${key}.json: {cache: false}

  train:
    foreach: ${pairs}
    do:
      cmd: python -m stages.train ${item.task} ${item.backbone}
      deps: [data/params_checked.txt, stages/train.py, stages/_main.py, pickbench/core, pickbench/sim,
             pickbench/tasks/__init__.py, "pickbench/tasks/${item.family}", "data/demos/${item.task}",
             "data/features/${item.task}/${item.backbone}"]
      params: [seed, "${item.task}", train.seeds, train.device, "train.${item.family}"]
      outs:
      - data/models/${item.task}/${item.backbone}
      - reports/metrics/train/${key}.json: {cache: false}
      plots:
      - reports/plots/train/${key}:
          cache: false
          x: ${item.x}
          y: ${item.y}

  evaluate:
    foreach: ${pairs}
    do:
      cmd: python -m stages.evaluate ${item.task} ${item.backbone}
      deps: [data/params_checked.txt, stages/evaluate.py, stages/_main.py, pickbench/core, pickbench/vision,
             pickbench/sim, pickbench/tasks/__init__.py, "pickbench/tasks/${item.family}",
             "data/features/${item.task}/${item.backbone}/channel_stats.npy",
             "data/models/${item.task}/${item.backbone}"]
      params: [seed, "${item.task}", features, "backbones.${item.backbone}", evaluate.seed,
               "evaluate.${item.family}", "${item.grasp}"]
      outs:
      - data/strips/${item.task}/${item.backbone}.npz
      - reports/metrics/evaluate/${key}.json: {cache: false}
      plots:
      - reports/plots/evaluate/${key}.csv:
          cache: false
          template: confusion
          x: ${item.trial_x}
          y: ${item.trial_y}

  report:
    cmd: python -m stages.report
    # and every pair's metrics, learning curves, per-trial outcomes (a folder dep follows all writing in it)
    deps: [data/params_checked.txt, stages/report.py, stages/_main.py, pickbench/core, pickbench/results,
           pickbench/tasks/__init__.py, reports/metrics/demos, reports/metrics/features, reports/metrics/train,
           reports/metrics/evaluate, reports/plots/train, reports/plots/evaluate, data/strips]
    params:
      - profile
      - report
      - cobot_grasp_hard.look  # the report describes the harder scenes from it
      - cobot_grasp_physics.moves.lifted_hold  # and how long a lifted object must stay held
    metrics:  # the headline results, per task and backbone: what `dvc exp show` and `dvc metrics diff` show
      - reports/metrics/summary.json: {cache: false}
    outs:
      - reports/README.md:
          cache: false
      - reports/figures:
          cache: false
      - reports/plots/report:
          cache: false

# The backbone comparison as plots (`dvc plots show`, `dvc plots diff <experiment>`): each task's success by
# backbone, from the report's comparison table, as bars from zero (.dvc/plots/success_by_backbone.json).
plots:
  - guide_pick success by backbone:
      {template: success_by_backbone, x: guide_pick_success_rate, y: {reports/plots/report/comparison.csv: backbone}}
  - cobot_grasp success by backbone:
      {template: success_by_backbone, x: cobot_grasp_success_rate, y: {reports/plots/report/comparison.csv: backbone}}
  - cobot_grasp_hard success by backbone:
      {template: success_by_backbone, x: cobot_grasp_hard_success_rate,
       y: {reports/plots/report/comparison.csv: backbone}}
