# The guide_pick world, read by demos@guide_pick and evaluate@guide_pick-*.
guide_pick:
  objects: [duck, cube, cylinder, random_003, random_009]
  camera:            # the stereo pair on the base's top front edge (GUIDE §8)
    forward: 0.24
    height: 0.25
    baseline: 0.12   # like the paper's ZED
    pitch_deg: 25.0
    fov_deg: 60.0
    size: 224
    renderer: tiny   # tiny (TinyRenderer, CPU) or egl (pybullet's EGL plugin: docs/speed.md); pixels differ
  step_length: 0.10  # m per forward/backward/left/right command
  turn_deg: 10.0     # per turn command
  move_seconds: 0.25
  drift:             # wheel drift, the paper's main failure cause
    length: 0.10
    heading_deg: 3.0
    yaw_deg: 1.0
  stop_band:         # where the expert stops: object ahead x_min..x_max, |y| <= y_max (m, robot frame)
    x_min: 0.47
    x_max: 0.63
    y_max: 0.08
    turn_beyond: 0.8
    turn_above_deg: 10.0
  step_limit: 30
