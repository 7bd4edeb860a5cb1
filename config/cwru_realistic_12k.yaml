# The CWRU-like drive-end rig as a real installation reads it: the
# accelerometer on the housing at 12 o'clock, the machine's own background, a
# ball spall that leaves the rolling track and comes back, and one seeded
# installation. Driven like config/cwru_6205_de_12k.yaml:
#   sizes  fault.diameter = 1.778e-4, 3.556e-4, 5.334e-4 m  (0.007, 0.014, 0.021 in)
#   types  fault.type = inner | outer | ball   (outer: 6 o'clock, start_angle 4.712)
#   speed  speed.initial = 188.18 (1797 rpm, 0 hp) ... 181.16 rad/s (1730 rpm, 3 hp)
#   installation.seed = N picks the installation (as at CWRU, one per fault and size)
# What each mechanism is and where its numbers come from: docs/realism.md.
# bearing-sim benchmark-diagnosability grades this preset as Smith & Randall
# graded the real records.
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
      ball_axis_wander: 0.2         # rad [assumed: the spall wanders some 11 deg off the track]
      ball_axis_correlation_time: 0.05   # s [assumed: a few ball revolutions]
      ball_track_offset: 0.0
      ball_track_width: 5.0e-4      # m [Hertz contact minor axis of a 6205 at this load]
    speed:
      initial: 188.18               # rad/s, 1797 rpm [CWRU, 0 hp]
    sampling:
      rate: 12000                   # Hz [CWRU]
      block_rate: 50.0
      oversample: 4                 # simulated at 48 kHz, anti-aliased by the DAQ
    sensor:
      mount_frequency: 3500.0       # Hz [assumed: magnetic-base accelerometer mount]
      mount_damping: 0.05
      noise_stddev: 0.05            # m/s^2 [assumed]
      seed: 0
    path:
      enabled: true
      sensor_angle: 1.5707963       # rad, 12 o'clock [CWRU: drive-end accelerometer]
      sensor_radius: 0.06           # m [assumed: motor end-bell]
      wave_speed: 3000.0            # m/s [assumed: shear waves in cast iron]
      far_side_gain: 0.3            # [assumed]
      interface_gain: 0.8           # [assumed]
      mode1_frequency: 1500.0       # Hz [assumed housing modes; CWRU's kurtogram bands
      mode1_damping: 0.05           #     lie around 2.5-4 kHz in Smith & Randall]
      mode1_gain: 0.03
      mode2_frequency: 2600.0
      mode2_damping: 0.03
      mode2_gain: 0.12
      mode3_frequency: 4000.0
      mode3_damping: 0.03
      mode3_gain: 0.08
    background:
      reference_speed: 188.5        # rad/s (1800 rpm)
      unbalance_level: 0.4          # m/s^2 [assumed]
      misalignment_level: 0.25
      looseness_level: 0.3
      looseness_harmonics: 10
      looseness_subharmonic: 0.15
      line_frequency: 60.0          # Hz [CWRU: 2 hp Reliance Electric motor on US mains]
      electrical_level: 0.3
      slot_count: 28                # [assumed]
      slot_level: 0.08
      slot_sideband_level: 0.04
      running_noise_level: 2.0      # m/s^2 RMS [assumed: the motor and its base]
      running_noise_corner: 200.0   # Hz [assumed]
      random_force_stddev: 0.3      # N [assumed]
      impact_rate: 1.0              # 1/s [assumed]
      impact_force: 10.0            # N [assumed]
      seed: 0
    installation:
      seed: 0
      variability: 1.0
