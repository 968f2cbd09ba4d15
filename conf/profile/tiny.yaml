# @package _global_
# The tests' profile: the whole pipeline in minutes. `dvc exp run -S profile=tiny`.
profile: tiny
# Small images: every trunk's cost falls with the pixels, and 64 still leaves a 4 x 4 map at stride 16.
guide_pick:
  camera:
    size: 64
cobot_grasp:       # and cobot_grasp_hard, whose world is cobot_grasp's
  camera:
    size: 64
demos:
  guide_pick:
    episodes: 10
    shard_size: 20
  cobot_grasp:
    episodes: 24
    shard_size: 12
features:
  scale_images: 8
  compile: false       # compiling would cost more than it saves at this size
train:
  seeds: 2
  guide_pick:
    guide_epochs: 3
    pick_epochs: 3
    patience: 2
  cobot_grasp:
    session1_episodes: 20
    session2_episodes: 10
    accuracy_every: 5
    accuracy_attempts: 3
evaluate:
  guide_pick:
    trials_per_distance: 1
  cobot_grasp:
    seen_episodes: 2
    unseen_episodes: 1
    wide_episodes: 1
