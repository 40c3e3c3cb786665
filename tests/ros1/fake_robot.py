#!/usr/bin/env python3
"""A scripted robot for `canopy ros1 run` safety tests (Debian's rospy).

Publishes /clock (sim time, paced to wall time), a pose that follows the
commanded /cmd_vel (a kinematic base, so driving forward makes progress and
canopy has no reason to recover) and a free local grid, so canopy's
wall_avoid drives forward, then in phases:

  malformed  one out-of-contract message on every input topic
  motion     records the forward speed canopy commands
  stale      stops the grid for 1.5 s: canopy must zero /cmd_vel
  gate_off   /activate_main_controller 0 mid-motion: a zero Twist at once,
             nothing but zeros while off; then 1 again: motion resumes
  clock      stops /clock for 1 s: the watchdog must zero /cmd_vel
  sigterm    sends SIGTERM to canopy; the last Twist must be zero

Usage: fake_robot.py REPORT.json CMD_VEL_TOPIC PID_FILE READY_FILE
(apriltag_ros classes on PYTHONPATH, see gen_apriltag_py.sh). Writes the
report (times in wall seconds) and exits.
"""
import json
import math
import os
import signal
import sys
import threading
import time


def in_motion(twists):
    """Mid-motion: the last command moves the base (any component). Forward
    in the motion phase; after the stale-grid phase canopy's recovery backs
    off (1.5 s without progress is a stall), which must be stopped too. The
    report's distances show the base really moved."""
    return bool(twists) and any(abs(c) > 1e-9 for c in twists[-1][1:])

import rospy
from apriltag_ros.msg import AprilTagDetection, AprilTagDetectionArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Int32, String

report_path, cmd_topic, pid_file, ready_file = sys.argv[1:5]
rospy.init_node("fake_robot", disable_signals=True)
rospy.set_param("/use_sim_time", True)

lock = threading.Lock()
twists = []  # (wall time, vx, vy, wz)


def on_twist(m):
    with lock:
        twists.append((time.time(), m.linear.x, m.linear.y, m.angular.z))


rospy.Subscriber(cmd_topic, Twist, on_twist)
status = {"n": 0}
rospy.Subscriber("/canopy/status", String, lambda m: status.__setitem__("n", status["n"] + 1))

P = lambda t, c, **kw: rospy.Publisher(t, c, queue_size=10, **kw)  # noqa: E731
clock_pub = P("/clock", Clock)
pose_pub = P("/orb_slam3/pose_corrected", PoseStamped)
grid_pub = P("/map/local_map/obstacle", OccupancyGrid)
tags_pub = P("/tag_detections", AprilTagDetectionArray)
gate_pub = P("/activate_main_controller", Int32, latch=True)
order_pub = P("/input_order_list", String, latch=True)
xy_pub = P("/yolo_rs/xy", PointStamped)
depth_pub = P("/yolo_rs/depth_xyz", PointStamped)
det_pub = P("/yolo_rs/object_detected", Int32)
grasp_pub = P("/grasping_success_mark", Int32)

state = {"clock": True, "grid": True, "sim_t": 1.0, "last_clock_wall": time.time(),
         "x": 0.0, "y": 0.0, "yaw": 0.0, "dist": 0.0}


def stamp():
    return rospy.Time.from_sec(state["sim_t"])


def free_grid():
    g = OccupancyGrid()
    g.header.stamp = stamp()
    g.header.frame_id = "camera_link"
    g.info.resolution = 0.1
    g.info.width = 200
    g.info.height = 200
    g.info.origin.position.x = -5.05
    g.info.origin.position.y = -10.05
    g.info.origin.orientation.w = 1.0
    g.data = [0] * (200 * 200)
    return g


GRID = free_grid()


def pump():
    """/clock at 100 Hz, pose at 50 Hz, grid at 10 Hz, all in sim time."""
    k = 0
    while not rospy.is_shutdown() and not state.get("quit"):
        time.sleep(0.01)
        if state["clock"]:
            state["sim_t"] += 0.01
            clock_pub.publish(Clock(clock=stamp()))
            state["last_clock_wall"] = time.time()
            # The base follows the latest command for this 10 ms step.
            with lock:
                _, vx, vy, wz = twists[-1] if twists else (0, 0.0, 0.0, 0.0)
            c, s_ = math.cos(state["yaw"]), math.sin(state["yaw"])
            state["x"] += (vx * c - vy * s_) * 0.01
            state["y"] += (vx * s_ + vy * c) * 0.01
            state["yaw"] += wz * 0.01
            state["dist"] += math.hypot(vx, vy) * 0.01
        k += 1
        if k % 2 == 0:
            p = PoseStamped()
            p.header.stamp = stamp()
            p.header.frame_id = "world"
            p.pose.position.x = state["x"]
            p.pose.position.y = state["y"]
            p.pose.orientation.z = math.sin(state["yaw"] / 2)
            p.pose.orientation.w = math.cos(state["yaw"] / 2)
            pose_pub.publish(p)
        if k % 10 == 0 and state["grid"]:
            GRID.header.stamp = stamp()
            grid_pub.publish(GRID)


threading.Thread(target=pump, daemon=True).start()
with open(ready_file, "w") as f:
    f.write("ready\n")

# Wait for canopy (its ~status topic).
t0 = time.time()
while status["n"] == 0 and time.time() - t0 < 60:
    time.sleep(0.05)
rep = {"canopy_seen": status["n"] > 0}
time.sleep(1.0)

# --- malformed: one bad message on every input -----------------------
gate_pub.publish(Int32(7))
order_pub.publish(String("   "))
bad_pose = PoseStamped()
bad_pose.header.stamp = stamp()
bad_pose.pose.position.x = float("nan")
bad_pose.pose.orientation.w = 1.0
pose_pub.publish(bad_pose)
bad_grid = free_grid()
bad_grid.data = [0] * 100
grid_pub.publish(bad_grid)
bad_tags = AprilTagDetectionArray()
d = AprilTagDetection()
d.id = [3]
d.size = [0.02]
d.pose.pose.pose.position.z = float("nan")
bad_tags.detections = [d]
tags_pub.publish(bad_tags)
bad_xy = PointStamped()
bad_xy.header.frame_id = "pizza"
xy_pub.publish(bad_xy)
bad_depth = PointStamped()
bad_depth.header.frame_id = "hamburger:x"
bad_depth.point.z = 0.3
depth_pub.publish(bad_depth)
det_pub.publish(Int32(5))
grasp_pub.publish(Int32(0))
time.sleep(0.5)

# --- motion -------------------------------------------------------------
order_pub.publish(String("1 hamburger"))
time.sleep(0.3)
gate_pub.publish(Int32(1))
t_gate = time.time()
while time.time() - t_gate < 10:
    with lock:
        moving = [t for t in twists if t[0] > t_gate and t[1] > 0]
    if moving:
        break
    time.sleep(0.02)
time.sleep(1.0)
with lock:
    moving = [t for t in twists if t[0] > t_gate and t[1] > 0]
rep["forward_speeds"] = sorted({round(t[1], 4) for t in moving})
rep["moved"] = bool(moving)
rep["distance_after_motion_m"] = state["dist"]

# --- stale grid -------------------------------------------------------
state["grid"] = False
t_stale = time.time()
time.sleep(1.5)
with lock:
    after = [t for t in twists if t[0] > t_stale]
zero_at = next((t[0] for t in after if t[1:] == (0.0, 0.0, 0.0)), None)
rep["stale_zero_after_s"] = None if zero_at is None else zero_at - t_stale
rep["stale_nonzero_late"] = sum(1 for t in after if t[0] > t_stale + 0.8 and t[1:] != (0.0, 0.0, 0.0))
state["grid"] = True
time.sleep(1.5)

# --- gate off mid-motion ----------------------------------------------
with lock:
    rep["moving_before_gate_off"] = in_motion(twists)
gate_pub.publish(Int32(0))
t_off = time.time()
time.sleep(1.5)
with lock:
    after = [t for t in twists if t[0] > t_off]
zero_at = next((t[0] for t in after if t[1:] == (0.0, 0.0, 0.0)), None)
rep["gate_off_zero_after_s"] = None if zero_at is None else zero_at - t_off
rep["gate_off_nonzero"] = sum(1 for t in after if t[0] > t_off + 0.1 and t[1:] != (0.0, 0.0, 0.0))
gate_pub.publish(Int32(1))
t_on = time.time()
time.sleep(1.5)
with lock:
    rep["resumed_after_gate_on"] = any(t[0] > t_on and t[1] > 0 for t in twists)

# --- clock stops: the watchdog ----------------------------------------
with lock:
    rep["moving_before_clock_stop"] = in_motion(twists)
state["clock"] = False
time.sleep(0.05)
t_last_clock = state["last_clock_wall"]
time.sleep(1.0)
with lock:
    after = [t for t in twists if t[0] > t_last_clock]
zero_at = next((t[0] for t in after if t[1:] == (0.0, 0.0, 0.0)), None)
rep["watchdog_zero_after_s"] = None if zero_at is None else zero_at - t_last_clock
rep["watchdog_nonzero_after"] = sum(1 for t in after if t[1:] != (0.0, 0.0, 0.0) and zero_at is not None and t[0] > zero_at)
state["clock"] = True
time.sleep(1.0)

# --- SIGTERM mid-run ------------------------------------------------
with lock:
    rep["moving_before_sigterm"] = in_motion(twists)
with open(pid_file) as f:
    pid = int(f.read().strip())
os.kill(pid, signal.SIGTERM)
t_term = time.time()
time.sleep(1.5)
with lock:
    after = [t for t in twists if t[0] > t_term]
rep["sigterm_last_twist_zero"] = bool(after) and after[-1][1:] == (0.0, 0.0, 0.0)
rep["twists_total"] = len(twists)
rep["distance_m"] = state["dist"]
rep["reverse_commands"] = sum(1 for t in twists if t[1] < -1e-9)
state["quit"] = True
with open(report_path, "w") as f:
    json.dump(rep, f, indent=1)
