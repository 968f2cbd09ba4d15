evaluate:
  seed: 1000               # trials draw from (evaluate.seed, "evaluate", episode): never a demo's seed
  guide_pick:
    distances: [0.5, 1.0, 1.5]
    trials_per_distance: 50
    bearing_deg: 25.0
