# A healthy start, an outer-race spall at 6 o'clock from 2 s, growing from
# 0.1 to 1.5 mm over 12 s; constant 300 rad/s. Times in s; SI units.
name: outer-race spall growing at 300 rad/s
events:
  - {at: 2.0, fault: {type: outer, bearing: right, diameter: 1.0e-4, angle: 4.71238898, name: spall}}
  - {at: 3.0, grow: {fault: spall, to: 1.5e-3, over: 12.0, law: exponential}}
