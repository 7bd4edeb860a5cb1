# The CWRU-like grid: fault types x the three CWRU defect sizes x the four CWRU
# speeds, in CWRU's .mat layout (X<nnn>_DE_time, X<nnn>_FE_time, X<nnn>RPM; DE is
# the right bearing, FE the left; acceleration in g, y axis).
#   bearing-sim dataset designs/cwru_grid.yaml --out data/cwru_like
# Healthy runs repeat once per size (the size does nothing without a fault), so the
# healthy class is as large as each fault class. Test on the slowest speed.
base: ../config/cwru_6205_de_12k.yaml
duration: 2.0
format: mat
seed: 2026
grid:
  fault.type: [none, inner, outer, ball]
  fault.diameter: [1.778e-4, 3.556e-4, 5.334e-4]    # 0.007, 0.014, 0.021 in
  speed.initial: [188.18, 185.56, 183.26, 181.16]   # 1797, 1772, 1750, 1730 rpm
random:
  sensor.noise_stddev: {uniform: [0.02, 0.2]}       # m/s^2
split: {by: speed.initial, test: [181.16]}
