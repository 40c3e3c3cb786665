#!/usr/bin/env python3
"""Drives `canopy ros1 run --rate 0.05 _tick_on_input:=true` on real time
(Debian's rospy): a pose at 2 Hz that follows /cmd_vel and a free local
grid at 1 Hz, then, per trial, the gate opened (canopy must drive forward)
and a blocked grid (canopy must turn). With a tick period of 20 s both
answers can only come from ticks on the messages' arrival.

Usage: tick_on_input.py REPORT.json TRIALS [GATE_TOPIC [READY_TOPIC]]
(defaults /activate_main_controller and /canopy/status: the node is up
once READY_TOPIC speaks; a skill node: its gate and state topics). Writes
the report (wall seconds from each stimulus to the command it caused;
null: none in 5 s).
"""
import json
import math
import sys
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import Int32, String

report_path, trials = sys.argv[1], int(sys.argv[2])
gate_topic = sys.argv[3] if len(sys.argv) > 3 else "/activate_main_controller"
ready_topic = sys.argv[4] if len(sys.argv) > 4 else "/canopy/status"
rospy.init_node("tick_on_input", disable_signals=True)

lock = threading.Lock()
twists = []  # (wall time, vx, wz)


def on_twist(m):
    with lock:
        twists.append((time.time(), m.linear.x, m.angular.z))


rospy.Subscriber("/cmd_vel", Twist, on_twist)
status = {"n": 0}
rospy.Subscriber(ready_topic, String, lambda m: status.__setitem__("n", status["n"] + 1))
pose_pub = rospy.Publisher("/orb_slam3/pose_corrected", PoseStamped, queue_size=10)
grid_pub = rospy.Publisher("/map/local_map/obstacle", OccupancyGrid, queue_size=10)
gate_pub = rospy.Publisher(gate_topic, Int32, queue_size=10, latch=True)


def grid(blocked):
    g = OccupancyGrid()
    g.header.stamp = rospy.Time.now()
    g.header.frame_id = "camera_link"
    g.info.resolution = 0.1
    g.info.width = 200
    g.info.height = 200
    g.info.origin.position.x = -5.05
    g.info.origin.position.y = -10.05
    g.info.origin.orientation.w = 1.0
    data = [0] * (200 * 200)
    if blocked:
        # A wall 0.2-0.6 m ahead, across the way (robot at cell (50, 100)).
        for row in range(95, 106):
            for col in range(52, 57):
                data[row * 200 + col] = 100
    g.data = data
    return g


state = {"x": 0.0, "y": 0.0, "yaw": 0.0, "blocked": False, "quit": False}


def pump():
    k, last = 0, time.time()
    while not rospy.is_shutdown() and not state["quit"]:
        time.sleep(0.05)
        now = time.time()
        with lock:
            _, vx, wz = twists[-1] if twists else (0, 0.0, 0.0)
        state["x"] += vx * math.cos(state["yaw"]) * (now - last)
        state["y"] += vx * math.sin(state["yaw"]) * (now - last)
        state["yaw"] += wz * (now - last)
        last = now
        k += 1
        if k % 10 == 0:
            p = PoseStamped()
            p.header.stamp = rospy.Time.now()
            p.header.frame_id = "world"
            p.pose.position.x, p.pose.position.y = state["x"], state["y"]
            p.pose.orientation.z = math.sin(state["yaw"] / 2)
            p.pose.orientation.w = math.cos(state["yaw"] / 2)
            pose_pub.publish(p)
        if k % 20 == 0:
            grid_pub.publish(grid(state["blocked"]))


def first_after(t0, pred, limit=5.0):
    while time.time() - t0 < limit:
        with lock:
            hit = next((t[0] for t in twists if t[0] > t0 and pred(t)), None)
        if hit is not None:
            return hit - t0
        time.sleep(0.005)
    return None


threading.Thread(target=pump, daemon=True).start()
t0 = time.time()
while status["n"] == 0 and time.time() - t0 < 60:
    time.sleep(0.05)
rep = {"canopy_seen": status["n"] > 0, "forward_after_s": [], "turn_after_s": []}
time.sleep(1.0)
for _ in range(trials):
    gate_pub.publish(Int32(0))
    state["blocked"] = False
    grid_pub.publish(grid(False))
    time.sleep(0.5)
    t_gate = time.time()
    gate_pub.publish(Int32(1))
    rep["forward_after_s"].append(first_after(t_gate, lambda t: t[1] > 0))
    time.sleep(0.3)
    state["blocked"] = True
    t_block = time.time()
    grid_pub.publish(grid(True))
    rep["turn_after_s"].append(first_after(t_block, lambda t: t[1] == 0 and t[2] != 0))
state["quit"] = True
gate_pub.publish(Int32(0))
time.sleep(0.3)
with open(report_path, "w") as f:
    json.dump(rep, f, indent=1)
