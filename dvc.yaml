# The pipeline, in the order data flows: demos -> features -> train -> evaluate -> report.
# Each stage lists only the params it reads, so a change reruns only its branch.
stages:
  demos:
    matrix:
      task: [guide_pick]
    cmd: python -m stages.demos ${item.task}
    deps:
      - stages/demos.py
      - pickbench/demos.py
      - pickbench/sim
      - pickbench/seeding.py
      - pickbench/store.py
    params:
      - seed
      - ${item.task}
      - demos.${item.task}
    outs:
      - data/demos/${item.task}
    metrics:
      - reports/metrics/demos/${item.task}.json:
          cache: false

  features:
    matrix:
      task: [guide_pick]
      backbone: [resnet50, vgg16, vgg19]
    cmd: python -m stages.features ${item.task} ${item.backbone}
    deps:
      - stages/features.py
      - pickbench/features.py
      - pickbench/backbones.py
      - pickbench/seeding.py
      - pickbench/store.py
      - data/demos/${item.task}
    params:
      - seed
      - features
      - backbones.${item.backbone}
    outs:
      - data/features/${item.task}/${item.backbone}
    metrics:
      - reports/metrics/features/${item.task}-${item.backbone}.json:
          cache: false

  train:
    matrix:
      task: [guide_pick]
      backbone: [resnet50, vgg16, vgg19]
    cmd: python -m stages.train ${item.task} ${item.backbone}
    deps:
      - stages/train.py
      - pickbench/learn
      - pickbench/heads.py
      - pickbench/policy.py
      - pickbench/sim
      - pickbench/seeding.py
      - pickbench/store.py
      - data/demos/${item.task}
      - data/features/${item.task}/${item.backbone}
    params:
      - seed
      - ${item.task}
      - train.${item.task}
    outs:
      - data/models/${item.task}/${item.backbone}.pt
    metrics:
      - reports/metrics/train/${item.task}-${item.backbone}.json:
          cache: false
    plots:
      - reports/plots/train/${item.task}-${item.backbone}-guide.csv:
          cache: false
          x: epoch
          y: held_out_loss
      - reports/plots/train/${item.task}-${item.backbone}-pick_paper.csv:
          cache: false
          x: epoch
          y: held_out_loss
      - reports/plots/train/${item.task}-${item.backbone}-pick_projection.csv:
          cache: false
          x: epoch
          y: held_out_loss

  evaluate:
    matrix:
      task: [guide_pick]
      backbone: [resnet50, vgg16, vgg19]
    cmd: python -m stages.evaluate ${item.task} ${item.backbone}
    deps:
      - stages/evaluate.py
      - pickbench/rollout.py
      - pickbench/policy.py
      - pickbench/heads.py
      - pickbench/sim
      - pickbench/features.py
      - pickbench/backbones.py
      - pickbench/seeding.py
      - pickbench/stats.py
      - data/features/${item.task}/${item.backbone}/channel_stats.npy
      - data/models/${item.task}/${item.backbone}.pt
    params:
      - seed
      - ${item.task}
      - features
      - backbones.${item.backbone}
      - evaluate.seed
      - evaluate.${item.task}
    metrics:
      - reports/metrics/evaluate/${item.task}-${item.backbone}.json:
          cache: false
    plots:
      - reports/plots/evaluate/${item.task}-${item.backbone}.csv:
          cache: false

  report:
    cmd: python -m stages.report
    deps:
      - stages/report.py
      - pickbench/report.py
      - pickbench/store.py
      - reports/metrics/demos/guide_pick.json
      - reports/metrics/features/guide_pick-resnet50.json
      - reports/metrics/features/guide_pick-vgg16.json
      - reports/metrics/features/guide_pick-vgg19.json
      - reports/metrics/train/guide_pick-resnet50.json
      - reports/metrics/train/guide_pick-vgg16.json
      - reports/metrics/train/guide_pick-vgg19.json
      - reports/metrics/evaluate/guide_pick-resnet50.json
      - reports/metrics/evaluate/guide_pick-vgg16.json
      - reports/metrics/evaluate/guide_pick-vgg19.json
    params:
      - profile
      - report
    outs:
      - reports/README.md:
          cache: false
      - reports/figures:
          cache: false
      - reports/plots/report:
          cache: false
