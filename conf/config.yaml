# Composed into params.yaml by `make params` and by `dvc exp run` (hydra.enabled in .dvc/config).
# One file per section; a profile overrides counts. The committed params.yaml is the paper profile.
defaults:
  - _self_
  - guide_pick
  - cobot_grasp
  - cobot_grasp_hard
  - cobot_grasp_physics
  - demos
  - features
  - train
  - evaluate
  - report
  - backbones
  - profile: paper

seed: 0
