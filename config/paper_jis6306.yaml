# The paper's case: JIS 6306 rolling bearing-rotor system with an inner-ring
# defect on the right bearing, at 300 rad/s ("Nonlinear Dynamic Analysis of a
# Rolling Bearing-Rotor System with an Inner Ring Fault", with the corrections
# of docs/model.md). SI units throughout. Each value says where it comes from:
#   [paper]    stated in the paper
#   [corrected] the paper's value corrected (see the README, "The model")
#   [assumed]  not in the paper; the project's documented default
/**:
  ros__parameters:
    rotor:
      disk_mass: 32.1               # kg, m_p [assumed]
      bearing_mass_left: 4.0        # kg, m_L [assumed]
      bearing_mass_right: 4.0       # kg, m_R [assumed]
      shaft_stiffness: 2.5e+7       # N/m, k [paper]
      disk_damping: 2100.0          # N*s/m, c_p [assumed, about 3 % damping]
      bearing_damping: 1050.0       # N*s/m, c_b [assumed]
      eccentricity: 1.0e-5          # m, e = 0.01 mm [paper]
      gravity: 9.81                 # m/s^2, g [assumed]
    bearing:
      pitch_diameter: 0.052         # m, D [corrected: the paper prints 104 mm, twice D;
                                    #   52 mm reproduces its Table 1]
      ball_diameter: 0.0119         # m, d = 11.9 mm [paper]
      ball_count: 8                 # N_b [paper]
      contact_angle: 0.0            # rad, T = 0 deg [paper]
      clearance: 5.0e-6             # m, gamma = 5 um [paper]
      contact_stiffness: 1.334e+10  # N/m^1.5, k_b [assumed: usual value for this model
                                    #   family; a Hertz calculation gives 1.07-1.17e10]
      inner_race_diameter: 0.0802   # m, D_i = 80.2 mm [paper; twice the real inner
                                    #   raceway diameter D - d, used by angle_mode paper]
    fault:
      type: inner                   # [paper] inner-ring defect
      bearing: right                # [paper] on the right bearing only
      diameter: 0.5e-3              # m, l_i = 0.5 mm [paper]
      depth: 1.0e-3                 # m, h_i = 1 mm [paper]; deeper than the 5.25 um drop
      angle_mode: paper             # beta = arcsin(l / D_i) = 6.234 mrad [paper, literal]
      start_angle: 0.0              # rad, theta_in = w t starts at 0 [paper]
      ball_index: 0                 # unused for an inner-ring defect
    speed:
      initial: 300.0                # rad/s, w = 300 rad/s, f_R = 47.746 Hz [paper]
      max: 1000.0                   # rad/s, speed-command limit [assumed]
      max_acceleration: 100.0       # rad/s^2, set-point ramp rate [assumed]
    sampling:
      rate: 48000                   # Hz, output sample rate [assumed]
      block_rate: 50.0              # Hz, 960 samples per block [assumed]
      max_step: 2.1e-5              # s, internal step; one RK4 step per sample at 48 kHz
    sensor:
      noise_stddev: 0.0             # m/s^2, noiseless as in the paper
      seed: 0
