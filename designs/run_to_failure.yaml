# Run to failure: a spall appears on a healthy rig and grows (inner race with a
# run-up and coast-down, or outer race at constant speed). Each run lasts its
# scenario (18 s and 15 s); the label is the fault at the end, onset_s when it
# appeared. Five repeats with random noise and unbalance.
#   bearing-sim dataset designs/run_to_failure.yaml --out data/rtf
base: ../config/healthy_jis6306.yaml
format: npz
channels: [right/accel, left/accel, shaft/speed]
seed: 5
repeats: 5
grid:
  scenario: [../scenarios/runup_inner_growth.yaml, ../scenarios/outer_growth.yaml]
random:
  sensor.noise_stddev: {uniform: [0.02, 0.1]}
  rotor.eccentricity: {uniform: [5.0e-6, 2.0e-5]}
# No split: with two conditions, any split without leakage puts each scenario
# wholly on one side. Add grid values (speeds, sizes) to split by condition.
