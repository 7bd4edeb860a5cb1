# A fleet for launch/fleet.launch.py: the CWRU-like drive-end rig with one
# fault per namespace, as a plant's condition-monitoring system would see it.
#   ros2 launch bearing_sim_ros fleet.launch.py \
#       config:=$(ros2 pkg prefix bearing_sim_ros)/share/bearing_sim_ros/rig/config/cwru_6205_de_12k.yaml \
#       faults:=$(ros2 pkg prefix bearing_sim_ros)/share/bearing_sim_ros/rig/config/fleets/cwru.yaml
rigs:
  - name: healthy
    set: {fault.type: none}
  - name: inner_007
    set: {fault.type: inner, fault.diameter: 1.778e-4}
  - name: ball_014
    set: {fault.type: ball, fault.diameter: 3.556e-4}
  - name: outer_021
    set: {fault.type: outer, fault.diameter: 5.334e-4, fault.start_angle: 4.71238898}
