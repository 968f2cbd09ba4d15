train:
  seeds: 3                 # trainings per pair (a count: seeds 0, 1, 2; or a list); each seed's head has trials of its own
  device: auto             # the heads' training: cuda where torch sees a CUDA GPU, else cpu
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
    width: 64              # the projection head's channels
    precision: auto        # the projection head's training forward: bf16 autocast where the CPU has native bf16
  cobot_grasp:
    mapping: projection    # the evaluated head; paper: the output CNN learns where the cells are in the image
    action: rotation       # fixed: the paper's wrist; rotation: one Q-map per wrist angle
    heads: [projection-rotation, projection-fixed, paper-fixed]  # trained, then executed on the same scenes
    val_fraction: 0.15     # scenes held out for the accuracy curve and train_success_rate
    session1_episodes: 1000  # paper: 1000, from scratch
    session2_episodes: 1500  # paper: 250 (batch 10); here 1500: the wrist angles need more (see README)
    batch_size: 10
    epsilon_start: 0.90
    epsilon_end: 0.05
    epsilon_decay: 200
    alpha: 0.7
    gamma: 0.90            # an episode is one grasp (paper 2, sec. 4): the next state is terminal
    lr: 0.001
    weight_decay: 0.0008
    positive_weight: 10.0  # Huber weight of the few cells that earn a reward
    width: 16              # the output CNN's channels
    precision: auto        # the output CNN's training forward: bf16 autocast where the CPU has native bf16
    accuracy_every: 10     # as the paper: accuracy every 10 episodes over 10 attempts
    accuracy_attempts: 10
