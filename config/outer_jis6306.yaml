# Outer-race spall on the right bearing of the paper's rig, fixed at 270 deg (6
# o'clock, the middle of the load zone). Signature: impacts at BPFO = 3.0846 f_R
# (147.28 Hz at 300 rad/s), of constant amplitude since the defect does not move:
# with no unbalance there is no f_R modulation and no BPFO +- f_R sidebands.
/**:
  ros__parameters:
    fault:
      type: outer
      bearing: right
      diameter: 0.5e-3              # m [assumed, as the paper's inner defect]
      depth: 1.0e-3                 # m
      angle_mode: geometric         # beta = 2 asin(l / (D + d)) = 15.6 mrad
      start_angle: 4.71238898       # rad, 270 deg: bottom of the race
    sensor:
      noise_stddev: 0.05            # m/s^2 [assumed: a good piezo accelerometer's floor]
