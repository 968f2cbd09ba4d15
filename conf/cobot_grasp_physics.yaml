# How cobot_grasp's grasps are carried out in physics, in both variants: read by demos@cobot_grasp* (the oracle's
# check grasp of every demo scene), evaluate@cobot_grasp* and the report (the lifted hold), not by training, whose
# rewards are geometric (eq. 3).
# Scenes settle and render at 50 solver iterations whatever this says, so a change here leaves the demo images,
# the features and the trained heads as they are: `dvc exp run -S cobot_grasp_physics.solver_iterations=25`
# reruns only the cobot demos (their oracle's check) and evaluate stages and the report, and `dvc metrics diff`
# shows what it cost in success. These values are every committed result's; faster grasps are measured in docs/speed.md.
cobot_grasp_physics:
  solver_iterations: 50  # while grasping; pybullet's default, GUIDE §8 measured 50-100 to work
  moves:                 # seconds of each move of the grasp, in order
    above: 0.8           # to 12 cm over the grasp point, gripper open
    down: 0.6            # down to grasp height
    close: 1.0           # the gripper closes
    closed_hold: 0.25    # still, before checking that the fingers touch an object
    lift: 1.0            # up 15 cm
    lifted_hold: 1.0     # still, aloft: success is judged after it (object raised and held by both fingers)
