# Standard task: variable speed. Every fault type through a 150 -> 450 -> 150 rad/s
# sweep on the calibrated realistic rig; the middle size held out, so the test split holds
# every class at a size the model has not seen.
#   bearing-sim benchmark-tasks --task variable_speed
base: ../config/cwru_realistic_12k.yaml
scenario: ../scenarios/speed_sweep.yaml            # sets the length: 7.5 s
format: npz
channels: [right/accel, shaft/angle, shaft/speed]
seed: 414
repeats: 2
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]
random:
  installation.seed: {integers: [0, 2147483647]}
  fault.start_angle: {choice: [4.71238898]}
split: {by: fault.diameter, test: [3.556e-4]}
