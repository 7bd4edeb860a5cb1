# Standard task: noise sweep. Train with the calibrated sensor noise, test with
# 10 and 30 times more (sensor.noise_stddev held out).
#   bearing-sim benchmark-tasks --task noise_sweep
base: ../config/cwru_realistic_12k.yaml
duration: 2.0
format: mat
seed: 413
repeats: 3
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]
  sensor.noise_stddev: [0.028, 0.28, 0.84]
random:
  installation.seed: {integers: [0, 2147483647]}
  background.seed: {integers: [0, 2147483647]}
  fault.start_angle: {choice: [4.71238898]}
  speed.initial: {uniform: [181.16, 188.18]}
split: {by: sensor.noise_stddev, test: [0.28, 0.84]}
