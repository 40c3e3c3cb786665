#!/usr/bin/env python3
"""Watches a canopy ROS 1 run from outside, as the authors' tools would.

Run with Debian's /usr/bin/python3 (rospy). Publishes the order and the
main gate, then records until the controller exits or the time limit:
/cmd_vel rates (messages per wall second), every /next_controller_action
(split at the first '---' as the original MainController does), every
/semantic_mapping_entries payload (json.loads, as the original's decision
and history nodes do), and the latest /canopy_sim/ground_truth. Writes a
JSON report to the path given as argv[1].
"""
import json
import sys
import time

import rospy
from geometry_msgs.msg import Twist
from std_msgs.msg import Int32, String

out_path = sys.argv[1]
order = sys.argv[2] if len(sys.argv) > 2 else ""
limit = float(sys.argv[3]) if len(sys.argv) > 3 else 600.0
done_file = sys.argv[4] if len(sys.argv) > 4 else ""

rospy.init_node("canopy_observer", anonymous=True, disable_signals=True)
report = {"cmd_vel_count": 0, "cmd_vel_nonzero": 0, "cmd_vel_times": [],
          "actions": [], "action_errors": [], "entries": [], "entry_errors": [],
          "truth": None, "markers": 0}


def on_cmd(m):
    report["cmd_vel_count"] += 1
    if m.linear.x or m.linear.y or m.angular.z:
        report["cmd_vel_nonzero"] += 1
    report["cmd_vel_times"].append(time.time())


def on_action(m):
    raw = m.data
    if "---" not in raw:
        report["action_errors"].append(raw)
        return
    d, t = raw.split("---", 1)
    report["actions"].append([d.strip().lower(), t.strip().lower()])


def on_entry(m):
    try:
        e = json.loads(m.data)
        assert isinstance(e["name"], str)
        assert all(" --- " in p for p in e["poi_pairs"])
        float(e["robot_pose_2d"]["x"]), float(e["robot_pose_2d"]["yaw"])
        report["entries"].append(e)
    except Exception as ex:  # noqa: BLE001 - the report says what failed
        report["entry_errors"].append("%s: %r" % (ex, m.data))


def on_truth(m):
    report["truth"] = json.loads(m.data)


rospy.Subscriber("/cmd_vel", Twist, on_cmd)
rospy.Subscriber("/next_controller_action", String, on_action)
rospy.Subscriber("/semantic_mapping_entries", String, on_entry)
rospy.Subscriber("/canopy_sim/ground_truth", String, on_truth)

gate = rospy.Publisher("/activate_main_controller", Int32, queue_size=1, latch=True)
order_pub = rospy.Publisher("/input_order_list", String, queue_size=1, latch=True)
time.sleep(1.0)
if order:
    order_pub.publish(String(order))
time.sleep(0.3)
gate.publish(Int32(1))

t0 = time.time()
import os
while time.time() - t0 < limit:
    if done_file and os.path.exists(done_file):
        break
    time.sleep(0.1)
time.sleep(0.5)
times = report.pop("cmd_vel_times")
span = (times[-1] - times[0]) if len(times) > 1 else 0.0
report["cmd_vel_rate_hz"] = (len(times) - 1) / span if span > 0 else 0.0
with open(out_path, "w") as f:
    json.dump(report, f)
