# Variable speed on the paper's rig: every fault type and two sizes through a
# 150 -> 450 -> 150 rad/s sweep, three repeats with random sensor noise.
#   bearing-sim dataset designs/variable_speed.yaml --out data/sweep
# The manifest's frequencies are at the initial speed (150 rad/s); the speed at
# each sample is the shaft/speed channel, the angle shaft/angle.
base: ../config/paper_jis6306.yaml
scenario: ../scenarios/speed_sweep.yaml            # sets the length: 7.5 s
format: npz
channels: [right/accel, left/accel, shaft/angle, shaft/speed]
seed: 11
repeats: 3
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [2.0e-4, 5.0e-4]
random:
  sensor.noise_stddev: {loguniform: [0.01, 0.3]}
split: {fractions: {train: 0.7, val: 0.15, test: 0.15}}
