# The cobot_grasp world, read by demos@cobot_grasp, train@cobot_grasp-* and evaluate@cobot_grasp-*.
cobot_grasp:
  seen: [duck, cube, cylinder, marker, random_003, random_009]  # demos, training, the seen evaluation
  unseen: [screwdriver, bar, block]                     # the unseen evaluation only (screwdriver: 15 x 1.8 cm)
  # The wide evaluation only: pybullet_data's random_urdfs by number, the first 24 outside the other sets that
  # the oracle lifts in 8 of 8 tries (`python -m tools.wide_set` applies that rule and prints this list).
  wide: [random_000, random_007, random_008, random_010, random_011, random_012, random_014, random_018,
         random_020, random_021, random_022, random_023, random_024, random_027, random_029, random_032,
         random_033, random_034, random_035, random_037, random_038, random_040, random_041, random_042]
  objects_min: 1
  objects_max: 3
  min_separation: 0.10   # m between object centres
  work_area:             # a square on the table ahead of the arm; the grasp grid covers it
    centre_x: 0.45
    side: 0.32
    margin: 0.03
  grid_cells: 32         # 1 cm cells: eq. 3's 2 cm radius covers several cell centres
  wrist_angles: 4        # the rotation variant: gripper yaws 0, 45, 90, 135 degrees
  angle_tolerance_deg: 45.0
  grasp_height: 0.006    # fingertips above the table: below the 1.8 cm screwdriver's axis (at 1.2 cm it squeezed out)
  camera:                # fixed RGB-D camera facing the robot across the work area
    distance: 0.7
    pitch_deg: 45.0
    fov_deg: 35.0
    size: 224
    depth_near: 0.4      # depth reaches the trunk as 8 bits over [depth_near, depth_far] m, on 3 channels
    depth_far: 1.0
    renderer: tiny       # tiny (TinyRenderer, CPU) or egl (pybullet's EGL plugin: docs/speed.md); pixels differ
