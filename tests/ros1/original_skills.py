#!/usr/bin/env python3
"""Imitates the original stack's skill nodes on their exact topics
(original-stack §1), with their quirks, for canopy's gated MainController:

- wall avoider: gate /activate_wall_avoider; /wall_avoider_state at 10 Hz
  (always FORWARD here);
- a tag comes into view 1 s after the avoider was gated on (and stays until
  the mapping ends), on /tag_detections;
- AprilTag approacher: /successful_mark sent on change only: 0 first (not
  aligned), 1 after 0.5 s, never repeated while unchanged;
- semantic mapper + decision maker: on /detecting_sign 1, after 1 s a
  latched /semantic_mapping_entries JSON and a /next_controller_action from
  the script (left---cafe, right---continue, straight---pickup);
- pre-entering: latched String trigger; latched "success";
- store entering: latched label and gate; latched /previous_turn_direction
  "left" and "success";
- grasping: latched /multi_object_task_success 1 (never 0);
- pickup: /activate_object_pickup 1 recorded.
The base: integrates /cmd_vel into the pose on /orb_slam3/pose_corrected
and publishes a free grid, so the MainController's own post-grasp turn runs
closed-loop. Real time (no /use_sim_time).

Usage: original_skills.py REPORT.json DONE_FILE LIMIT_S
"""
import json
import math
import os
import sys
import threading
import time

import rospy
from apriltag_ros.msg import AprilTagDetection, AprilTagDetectionArray
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import Int32, String

report_path, done_file, limit = sys.argv[1], sys.argv[2], float(sys.argv[3])
rospy.init_node("original_skills", disable_signals=True)
lock = threading.Lock()
log = []  # (t, topic, value) of everything the MainController sent
state = {"wa": 0, "tag": False, "yaw": 0.0, "wz": 0.0, "cycle": 0, "wz_log": []}
ACTIONS = ["left---cafe", "right---continue", "straight---pickup"]

P = lambda t, c, latch=False: rospy.Publisher(t, c, queue_size=10, latch=latch)  # noqa: E731
wa_state = P("/wall_avoider_state", String)
tags = P("/tag_detections", AprilTagDetectionArray)
at_mark = P("/successful_mark", Int32)
entries = P("/semantic_mapping_entries", String, True)
action = P("/next_controller_action", String)
pe_done = P("/pre_entering_finished", String, True)
es_mark = P("/successful_mark_entering_store", String, True)
es_side = P("/previous_turn_direction", String, True)
og_done = P("/multi_object_task_success", Int32, True)
pose_pub = P("/orb_slam3/pose_corrected", PoseStamped)
grid_pub = P("/map/local_map/obstacle", OccupancyGrid)
at_last = {"v": None}


def record(topic, value):
    with lock:
        log.append((time.time(), topic, value))


def later(delay, f):
    threading.Timer(delay, f).start()


def on_wa(m):
    record("/activate_wall_avoider", m.data)
    state["wa"] = m.data
    if m.data == 1:
        c = state["cycle"]
        later(1.0, lambda: state.__setitem__("tag", state["cycle"] == c))


def at_send(v):
    if at_last["v"] != v:  # the original sends on change only
        at_last["v"] = v
        at_mark.publish(Int32(v))


def on_at(m):
    record("/activate_apriltag_approacher", m.data)
    if m.data == 1:
        at_send(0)
        later(0.5, lambda: at_send(1))


def on_sign(m):
    record("/detecting_sign", m.data)
    if m.data == 1:
        c = state["cycle"]

        def answer():
            entries.publish(String(json.dumps({
                "name": "junction_%d" % (c + 1),
                "poi_pairs": ["left --- cafe", "right --- pharmacy", "straight --- pickup"],
                "created_at_unix": time.time(),
                "robot_pose_2d": {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0}})))
            action.publish(String(ACTIONS[min(c, len(ACTIONS) - 1)]))
            state["tag"] = False
            state["cycle"] = c + 1
        later(1.0, answer)


def on_pe(m):
    record("/activate_pre_entering", m.data)
    later(0.5, lambda: pe_done.publish(String("success")))


def on_label(m):
    record("/entering_store_target_label", m.data)


def on_es(m):
    record("/activate_entering_store", m.data)
    if m.data == 1:
        def done():
            es_side.publish(String("left"))
            es_mark.publish(String("success"))
        later(0.5, done)


def on_og(m):
    record("/activate_object_approaching_grasping_node", m.data)
    if m.data == 1:
        later(0.5, lambda: og_done.publish(Int32(1)))


def on_pk(m):
    record("/activate_object_pickup", m.data)


def on_cmd(m):
    state["wz"] = m.angular.z
    if m.angular.z != 0.0:
        with lock:
            state["wz_log"].append(m.angular.z)


for topic, typ, cb in [
    ("/activate_wall_avoider", Int32, on_wa),
    ("/activate_apriltag_approacher", Int32, on_at),
    ("/detecting_sign", Int32, on_sign),
    ("/activate_pre_entering", String, on_pe),
    ("/entering_store_target_label", String, on_label),
    ("/activate_entering_store", Int32, on_es),
    ("/activate_object_approaching_grasping_node", Int32, on_og),
    ("/activate_object_pickup", Int32, on_pk),
    ("/cmd_vel", Twist, on_cmd),
]:
    rospy.Subscriber(topic, typ, cb)

grid = OccupancyGrid()
grid.header.frame_id = "camera_link"
grid.info.resolution = 0.1
grid.info.width = 200
grid.info.height = 200
grid.info.origin.position.x = -5.05
grid.info.origin.position.y = -10.05
grid.info.origin.orientation.w = 1.0
grid.data = [0] * 40000

t0 = time.time()
k = 0
while time.time() - t0 < limit and not os.path.exists(done_file):
    time.sleep(0.02)
    k += 1
    state["yaw"] += state["wz"] * 0.02
    p = PoseStamped()
    p.header.stamp = rospy.Time.now()
    p.header.frame_id = "world"
    p.pose.orientation.z = math.sin(state["yaw"] / 2)
    p.pose.orientation.w = math.cos(state["yaw"] / 2)
    pose_pub.publish(p)
    if k % 5 == 0:
        grid.header.stamp = rospy.Time.now()
        grid_pub.publish(grid)
        wa_state.publish(String("FORWARD"))
    if state["tag"]:
        a = AprilTagDetectionArray()
        a.header.stamp = rospy.Time.now()
        d = AprilTagDetection()
        d.id = [7]
        d.size = [0.021]
        d.pose.pose.pose.position.z = 0.5
        d.pose.pose.pose.orientation.w = 1.0
        a.detections = [d]
        tags.publish(a)

with open(report_path, "w") as f:
    json.dump({"log": log, "wz": state["wz_log"], "cycles": state["cycle"]}, f)
