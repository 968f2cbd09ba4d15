seed: 0
guide_pick:
  objects:
  - duck
  - cube
  - cylinder
  - random_003
  - random_009
  camera:
    forward: 0.24
    height: 0.25
    baseline: 0.12
    pitch_deg: 25.0
    fov_deg: 60.0
    size: 224
    renderer: tiny
  step_length: 0.1
  turn_deg: 10.0
  move_seconds: 0.25
  drift:
    length: 0.1
    heading_deg: 3.0
    yaw_deg: 1.0
  stop_band:
    x_min: 0.47
    x_max: 0.63
    y_max: 0.08
    turn_beyond: 0.8
    turn_above_deg: 10.0
  step_limit: 30
cobot_grasp:
  seen:
  - duck
  - cube
  - cylinder
  - marker
  - random_003
  - random_009
  unseen:
  - screwdriver
  - bar
  - block
  wide:
  - random_000
  - random_007
  - random_008
  - random_010
  - random_011
  - random_012
  - random_014
  - random_018
  - random_020
  - random_021
  - random_022
  - random_023
  - random_024
  - random_027
  - random_029
  - random_032
  - random_033
  - random_034
  - random_035
  - random_037
  - random_038
  - random_040
  - random_041
  - random_042
  objects_min: 1
  objects_max: 3
  min_separation: 0.1
  work_area:
    centre_x: 0.45
    side: 0.32
    margin: 0.03
  grid_cells: 32
  wrist_angles: 4
  angle_tolerance_deg: 45.0
  grasp_height: 0.006
  camera:
    distance: 0.7
    pitch_deg: 45.0
    fov_deg: 35.0
    size: 224
    depth_near: 0.4
    depth_far: 1.0
    renderer: tiny
cobot_grasp_hard:
  world:
    seen:
    - duck
    - cube
    - cylinder
    - marker
    - random_003
    - random_009
    unseen:
    - screwdriver
    - bar
    - block
    wide:
    - random_000
    - random_007
    - random_008
    - random_010
    - random_011
    - random_012
    - random_014
    - random_018
    - random_020
    - random_021
    - random_022
    - random_023
    - random_024
    - random_027
    - random_029
    - random_032
    - random_033
    - random_034
    - random_035
    - random_037
    - random_038
    - random_040
    - random_041
    - random_042
    objects_min: 1
    objects_max: 3
    min_separation: 0.1
    work_area:
      centre_x: 0.45
      side: 0.32
      margin: 0.03
    grid_cells: 32
    wrist_angles: 4
    angle_tolerance_deg: 45.0
    grasp_height: 0.006
    camera:
      distance: 0.7
      pitch_deg: 45.0
      fov_deg: 35.0
      size: 224
      depth_near: 0.4
      depth_far: 1.0
      renderer: tiny
  look:
    texture: true
    lighting: true
    patches_max: 4
    patch_side:
    - 0.03
    - 0.12
    distractors_max: 2
    distractor_side:
    - 0.09
    - 0.14
    distractor_height:
    - 0.02
    - 0.05
    depth_noise: 0.004
    depth_dropout: 0.02
cobot_grasp_physics:
  solver_iterations: 50
  moves:
    above: 0.8
    down: 0.6
    close: 1.0
    closed_hold: 0.25
    lift: 1.0
    lifted_hold: 1.0
demos:
  guide_pick:
    episodes: 400
    distance_min: 0.5
    distance_max: 1.5
    bearing_deg: 25.0
    noise_prob: 0.2
    extra_stop_views: 2
    shard_size: 500
  cobot_grasp:
    episodes: 800
    shard_size: 400
features:
  layer: stride16
  batch_size: 32
  precision: auto
  scale_images: 64
  compile: true
  trunk_batch: 0
  device: auto
train:
  seeds: 3
  device: auto
  guide_pick:
    pick_head: projection
    target_range: train
    test_fraction: 0.15
    val_fraction: 0.15
    batch_size: 64
    lr: 0.001
    weight_decay: 0.0001
    guide_epochs: 30
    pick_epochs: 60
    patience: 6
    grid_cell: 0.015
    yaw_bins: 12
    width: 64
    precision: auto
  cobot_grasp:
    mapping: projection
    action: rotation
    heads:
    - projection-rotation
    - projection-fixed
    - paper-fixed
    val_fraction: 0.15
    session1_episodes: 1000
    session2_episodes: 1500
    batch_size: 10
    epsilon_start: 0.9
    epsilon_end: 0.05
    epsilon_decay: 200
    alpha: 0.7
    gamma: 0.9
    lr: 0.001
    weight_decay: 0.0008
    positive_weight: 10.0
    width: 16
    precision: auto
    accuracy_every: 10
    accuracy_attempts: 10
evaluate:
  seed: 1000
  guide_pick:
    distances:
    - 0.5
    - 1.0
    - 1.5
    trials_per_distance: 17
    bearing_deg: 25.0
    drift_scale: 1.0
  cobot_grasp:
    seen_episodes: 67
    unseen_episodes: 34
    wide_episodes: 34
report:
  decimals: 1
backbones:
  resnet50:
    weights: auto
    trunk_seed: 0
  vgg16:
    weights: auto
    trunk_seed: 0
  vgg19:
    weights: auto
    trunk_seed: 0
  mobilenet_v2:
    weights: auto
    trunk_seed: 0
  densenet121:
    weights: auto
    trunk_seed: 0
  resnext50_32x4d:
    weights: auto
    trunk_seed: 0
  mnasnet1_0:
    weights: auto
    trunk_seed: 0
  pixels:
    weights: auto
    trunk_seed: 0
profile: paper
