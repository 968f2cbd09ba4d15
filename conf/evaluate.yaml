evaluate:
  seed: 1000               # trials draw from (evaluate.seed, "evaluate", episode, training seed): never a demo's seed
  guide_pick:
    distances: [0.5, 1.0, 1.5]
    trials_per_distance: 17  # per training seed: 3 x 17 = 51 at each distance (paper 1: 15-25)
    bearing_deg: 25.0
    drift_scale: 1.0       # x guide_pick.drift, in the trials only: sweep it without new demos or training
  cobot_grasp:
    seen_episodes: 67      # per training seed: 3 x 67 = 201 (paper: 200, rubber duck)
    unseen_episodes: 34    # per training seed: 3 x 34 = 102 (paper: 100, screwdriver)
    wide_episodes: 34      # per training seed: 3 x 34 = 102 scenes of the wide set (cobot_grasp.wide)
