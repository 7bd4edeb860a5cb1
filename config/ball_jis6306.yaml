# Spall on one ball of the right bearing of the paper's rig. The defect turns
# with the ball spin and meets the outer and the inner race in turn, so the
# impacts come at 2 x BSF = 4.1410 f_R (197.71 Hz at 300 rad/s). It is only
# loaded while its ball is in the load zone, so the amplitude is modulated at
# the cage frequency FTF (18.41 Hz): sidebands at 2 BSF +- FTF.
# Measured (right accelerometer y, envelope recipe of docs/model.md, 4 s after
# 0.3 s): 2 BSF 47.7 dB, 2 BSF -+ FTF 47.5 / 47.2 dB, modulation at 18.40 Hz with
# depth 0.99. With angle_mode: paper the 2 BSF line stands at 41.1 dB.
/**:
  ros__parameters:
    fault:
      type: ball
      bearing: right
      diameter: 0.5e-3              # m [assumed]
      depth: 1.0e-3                 # m
      angle_mode: geometric         # beta = 2 asin(l / d) = 84 mrad of spin
      start_angle: 0.0              # rad, spin phase at t = 0
      ball_index: 0
    sensor:
      noise_stddev: 0.05            # m/s^2 [assumed: a good piezo accelerometer's floor]
