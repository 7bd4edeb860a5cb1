# A CWRU-like set-up: the drive-end 6205-2RS JEM SKF deep-groove bearing of the
# Case Western Reserve University bearing data centre, at 12 kHz. Set the
# defect size and type with --set (or ros2 param set):
#   sizes  fault.diameter = 1.778e-4, 3.556e-4, 5.334e-4 m  (0.007, 0.014, 0.021 in)
#   types  fault.type = inner | outer | ball   (outer: 6 o'clock, start_angle 4.712)
#   speed  speed.initial = 188.18 (1797 rpm, 0 hp) ... 181.16 rad/s (1730 rpm, 3 hp)
# Kinematics as CWRU publishes them: BPFI 5.4152, BPFO 3.5848, FTF 0.3983 f_R;
# CWRU's "ball spin 4.7135" is 2 x BSF (BSF = 2.3567 f_R).
#
# What is assumed: CWRU gives the bearing geometry, defect sizes, speeds and
# sampling, not the rotor, so the rotor is the paper's (a stand-in: the motor's
# own masses and stiffness are not published); the motor load is a torque and is
# not modelled as radial load. Contact stiffness, clearance, mount resonance,
# noise and slip are typical values, not measured ones.
/**:
  ros__parameters:
    bearing:
      pitch_diameter: 0.039040      # m, 1.537 in [CWRU]
      ball_diameter: 0.007940       # m, 0.3126 in [CWRU]
      ball_count: 9                 # [CWRU]
      contact_angle: 0.0
      clearance: 5.0e-6             # m [assumed; C0 radial clearance of a 6205 is 5-20 um]
      contact_stiffness: 8.0e+9     # N/m^1.5 [assumed, Hertz estimate for a 6205]
      slip_stddev: 0.01             # [assumed, 1 % cage slip]
      slip_correlation_time: 0.05
    fault:
      type: inner
      bearing: right                # the drive end
      diameter: 1.778e-4            # m, 0.007 in [CWRU]
      depth: 2.794e-4               # m, 0.011 in [CWRU, EDM depth]
      angle_mode: geometric
      start_angle: 0.0
    speed:
      initial: 188.18               # rad/s, 1797 rpm [CWRU, 0 hp]
    sampling:
      rate: 12000                  # Hz [CWRU]
      block_rate: 50.0
      oversample: 4                 # simulated at 48 kHz, anti-aliased by the DAQ
    sensor:
      mount_frequency: 3500.0       # Hz [assumed: magnetic-base accelerometer mount]
      mount_damping: 0.05
      noise_stddev: 0.05            # m/s^2 [assumed]
      seed: 0
