# Standard task: cross-installation. Six fitted bearings, every fault on each;
# train on four, test on two the model never met (installation.seed held out).
#   bearing-sim benchmark-tasks --task cross_installation
base: ../config/cwru_realistic_12k.yaml
duration: 2.0
format: mat
seed: 412
grid:
  installation.seed: [1, 2, 3, 4, 5, 6]
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]
  speed.initial: [188.18, 181.16]
random:
  background.seed: {integers: [0, 2147483647]}
  fault.start_angle: {choice: [4.71238898]}
split: {by: installation.seed, test: [5, 6]}
