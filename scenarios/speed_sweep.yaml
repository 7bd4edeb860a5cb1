# A slow run-up from 150 to 450 rad/s and back, for order-tracking work.
# Times in s from the start of the run; SI units.
name: speed sweep 150 -> 450 -> 150 rad/s
events:
  - {at: 0.0, speed: 150.0}
  - {at: 0.5, ramp: {to: 450.0, rate: 100.0}}     # 3 s up
  - {at: 4.5, ramp: {to: 150.0, rate: 100.0}}     # 3 s down, done at 7.5 s
