# The sim-to-real task: the calibrated realistic 12 kHz rig on CWRU's grid, every
# run its own installation, to train models that are then scored on real records.
#   bearing-sim benchmark-sim2real --design designs/sim2real_cwru_12k.yaml --real DIR
# 4 classes x 3 sizes x 4 speeds = 48 conditions, 3 repeats each (144 runs); the
# healthy runs repeat once per size, so every class has 36 runs. The outer-race
# defect sits at one of CWRU's three positions (6, 3 or 12 o'clock). Whole
# conditions are held out for the test split, and no installation is in both.
base: ../config/cwru_realistic_12k.yaml
duration: 4.0
format: mat
seed: 40
repeats: 3
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]    # 0.007, 0.014, 0.021 in
  speed.initial: [188.18, 185.56, 183.26, 181.16]   # 1797, 1772, 1750, 1730 rpm
random:
  installation.seed: {integers: [0, 2147483647]}
  fault.start_angle: {choice: [4.71238898, 0.0, 1.57079633]}   # rad: 6, 3, 12 o'clock
  background.seed: {integers: [0, 2147483647]}   # the machine's own noise, per run
split: {fractions: {train: 0.75, test: 0.25}}
