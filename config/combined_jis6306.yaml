# Two defects at once: the paper's inner-race spall on the right bearing and an
# outer-race spall on the left one. Right accelerometer: BPFI with f_R
# sidebands; left accelerometer: BPFO.
/**:
  ros__parameters:
    fault:
      type: inner
      bearing: right
      diameter: 0.5e-3
      angle_mode: geometric
      start_angle: 0.0
      additional: ["outer left 0.5e-3 angle=4.71238898"]
    sensor:
      noise_stddev: 0.05            # m/s^2 [assumed: a good piezo accelerometer's floor]
