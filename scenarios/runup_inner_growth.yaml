# Run-up, a spall that appears and grows, an unbalance change and a coast-down.
# Times in s from the start of the run; SI units. Use with any config:
#   bearing-sim simulate --config config/healthy_jis6306.yaml --scenario scenarios/runup_inner_growth.yaml -d 20 --record runs/growth
#   ros2 run bearing_sim_ros bearing_sim_node --ros-args --params-file config/healthy_jis6306.yaml -p scenario:=scenarios/runup_inner_growth.yaml
name: run-up, inner-race spall growing, coast-down
events:
  - {at: 0.0, speed: 150.0}
  - {at: 1.0, ramp: {to: 300.0, rate: 100.0}}              # run-up, 1.5 s
  - {at: 4.0, fault: {type: inner, bearing: right, diameter: 1.0e-4, name: spall}}
  - {at: 5.0, grow: {fault: spall, to: 8.0e-4, over: 8.0, law: exponential}}
  - {at: 9.0, unbalance: 2.0e-5}
  - {at: 14.0, ramp: {to: 100.0, rate: 50.0}}              # coast-down, 4 s
