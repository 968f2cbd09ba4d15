# @package _global_
# The tests' profile: the whole pipeline in minutes. `dvc exp run -S profile=tiny`.
profile: tiny
demos:
  guide_pick:
    episodes: 10
    shard_size: 20
    workers: 2
  cobot_grasp:
    episodes: 24
    shard_size: 12
features:
  scale_images: 8
  compile: false       # compiling would cost more than it saves at this size
train:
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
    seen_episodes: 3
    unseen_episodes: 2
