#!/usr/bin/env bash
# Re-make docs/dashboard.png the way a user sees the live rig: a rerun web viewer
# on 127.0.0.1, the node pushing to it, opened in headless Chromium.
#
# Needs Debian's chromium (apt-get install chromium) and playwright-core from npm
# (npm install --prefix /tmp/pw playwright-core@1). Run from the repository root
# after `make venv`.
set -euo pipefail
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
PW=${PW:-/tmp/pw}
RB=$(.venv/bin/python -c "import rerun_cli, os; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))")
"$RB" --bind 127.0.0.1 --port 9877 --serve-web --web-viewer-port 9091 >/dev/null 2>&1 &
SERVER=$!
trap 'kill $SERVER 2>/dev/null || true' EXIT
sleep 2
.venv/bin/bearing_sim_node --ros-args --params-file config/paper_jis6306.yaml -p fault.type:=none \
    -p rerun:=connect -p rerun_target:=rerun+http://127.0.0.1:9877/proxy &
NODE=$!
sleep 4
.venv/bin/python - <<'PY'
import time
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64
rclpy.init()
n = Node("screenshot_driver")
speed = n.create_publisher(Float64, "/bearing_sim/speed_cmd", 10)
params = AsyncParameterClient(n, "/bearing_sim")
params.wait_for_services(10.0)
time.sleep(3)
speed.publish(Float64(data=360.0))             # run up
time.sleep(4)
done = params.set_parameters([Parameter("fault.type", value="inner")])   # inject the fault
rclpy.spin_until_future_complete(n, done, timeout_sec=5)
time.sleep(8)
n.destroy_node()
rclpy.shutdown()
PY
kill -INT $NODE; wait $NODE || true
# A software-rendered viewer needs time to take in 18 s of data on a small machine.
NODE_PATH=$PW/node_modules node docs/screenshot/shot.js \
    "http://127.0.0.1:9091/?url=rerun%2Bhttp://127.0.0.1:9877/proxy" docs/dashboard.png 100000
