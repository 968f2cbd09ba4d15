train:
  guide_pick:
    pick_head: projection  # paper: joint angles by FC + sigmoid; projection: floor-cell map through the calibrated cameras, then IK
    target_range: train    # eq. 1's A_min / A_max: the training targets' range (train) or the joint limits
    test_fraction: 0.15    # episodes held out for the offline test metrics
    val_fraction: 0.15     # episodes held out for early stopping
    batch_size: 64
    lr: 0.001
    weight_decay: 0.0001
    guide_epochs: 30
    pick_epochs: 60
    patience: 6
    grid_cell: 0.015
    yaw_bins: 12
