# Smith, W. A. and Randall, R. B. (2015). Rolling element bearing diagnostics using
# the Case Western Reserve University data: A benchmark study. Mechanical Systems and
# Signal Processing 64-65, 100-131. doi:10.1016/j.ymssp.2015.04.021
#
# The best grade per record over their methods, for the 12 kHz drive-end records,
# drive-end accelerometer, at the four loads (0-3 hp, 1797-1730 rpm).
# Y: clearly diagnosable; P: partially; N: not diagnosable.
citation: >-
  W. A. Smith, R. B. Randall, Rolling element bearing diagnostics using the Case
  Western Reserve University data: a benchmark study, MSSP 64-65 (2015) 100-131
records: 12 kHz drive end, drive-end accelerometer, 0-3 hp
best_grade:
  inner:   {sizes_in: [0.007, 0.014, 0.021], Y: 12, P: 0, N: 0}
  ball:    {sizes_in: [0.007, 0.014, 0.021], Y: 3, P: 4, N: 5}
  outer:   {sizes_in: [0.007, 0.014, 0.021], position: "6 o'clock", Y: 9, P: 2, N: 1}
# All 16 ball records, 0.028 in included: 7 Y, 4 P, 5 N.
notes: >-
  Ball faults are the hardest: no ball record shows the classic symptoms, and only
  the larger ones show in the envelope of the raw signal. The outcome depends less
  on size, speed or load than on each installation (the authors suspect looseness
  that varied from one fitting to the next).
