# Standard task: cross-speed. Train at 1797-1750 rpm, test at 1730 rpm (3 hp),
# on the calibrated realistic rig; every run its own installation.
#   bearing-sim benchmark-tasks --task cross_speed
base: ../config/cwru_realistic_12k.yaml
duration: 2.0
format: mat
seed: 411
repeats: 2
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]
  speed.initial: [188.18, 185.56, 183.26, 181.16]
random:
  installation.seed: {integers: [0, 2147483647]}
  background.seed: {integers: [0, 2147483647]}
  fault.start_angle: {choice: [4.71238898]}
split: {by: speed.initial, test: [181.16]}
