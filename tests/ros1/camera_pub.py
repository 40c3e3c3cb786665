#!/usr/bin/python3
"""Plays camera frames to a ROS detector and records what it publishes.

usage: camera_pub.py MANIFEST.json RESULT.json

The manifest (written by tests/ros1_detect.rs) lists frames, each with raw
colour bytes, optionally raw depth bytes and camera info, and a list of
malformed messages. For each frame the script publishes depth and camera
info, then the colour image, and waits until the detector answers on
/yolo_rs/object_detected (one message per frame). Then it sends the
malformed messages, one good frame again (the node must still be alive)
and records the detector's ~status. Everything received goes into
RESULT.json, grouped by the stamp of the frame it answers.

Mode "stream" (for canopy ros1 run --perception onnx) instead publishes
the frames in a loop at --rate, with a PoseStamped on
/orb_slam3/pose_corrected, until killed; it also sends a decoy
/yolo_rs/xy detection that a robot fed in-process must not read.
"""
import json
import sys
import time

import rospy
from geometry_msgs.msg import PointStamped, PoseStamped
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header, Int32, String


def load(manifest):
    with open(manifest) as f:
        return json.load(f)


def raw(path):
    with open(path, "rb") as f:
        return f.read()


def image(spec, stamp, frame_id):
    m = Image()
    m.header = Header(stamp=stamp, frame_id=frame_id)
    m.width = spec["width"]
    m.height = spec["height"]
    m.encoding = spec["encoding"]
    m.is_bigendian = spec.get("is_bigendian", 0)
    m.step = spec["step"]
    m.data = raw(spec["file"])
    return m


def info(spec, stamp):
    m = CameraInfo()
    m.header = Header(stamp=stamp, frame_id="camera_optical")
    m.width = spec["width"]
    m.height = spec["height"]
    m.distortion_model = "plumb_bob"
    m.D = [0.0] * 5
    m.K = spec["K"]
    m.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    m.P = [spec["K"][0], 0, spec["K"][2], 0, 0, spec["K"][4], spec["K"][5], 0, 0, 0, 1, 0]
    return m


def point(m):
    return {
        "frame_id": m.header.frame_id,
        "stamp": m.header.stamp.to_sec(),
        "x": m.point.x,
        "y": m.point.y,
        "z": m.point.z,
    }


def detect_mode(man, out_path):
    topics = man["topics"]
    pub_c = rospy.Publisher(topics["color"], Image, queue_size=4)
    pub_d = rospy.Publisher(topics["depth"], Image, queue_size=4)
    pub_i = rospy.Publisher(topics["info"], CameraInfo, queue_size=4)
    got = {"xy": [], "depth_xyz": [], "object_detected": [], "annotated": [], "status": []}
    subs = [
        rospy.Subscriber("/yolo_rs/xy", PointStamped, lambda m: got["xy"].append(point(m))),
        rospy.Subscriber("/yolo_rs/depth_xyz", PointStamped, lambda m: got["depth_xyz"].append(point(m))),
        rospy.Subscriber("/yolo_rs/object_detected", Int32, lambda m: got["object_detected"].append(m.data)),
    ]
    subs.append(rospy.Subscriber(
        "/yolo_rs/image_annotated",
        Image,
        lambda m: got["annotated"].append(
            {"stamp": m.header.stamp.to_sec(), "width": m.width, "height": m.height,
             "encoding": m.encoding, "step": m.step, "bytes": len(m.data)}
        ),
    ))
    rospy.Subscriber(man["status_topic"], String, lambda m: got["status"].append(json.loads(m.data)))

    deadline = time.time() + 60
    while time.time() < deadline and (
        pub_c.get_num_connections() == 0
        or pub_d.get_num_connections() == 0
        or pub_i.get_num_connections() == 0
        or any(s.get_num_connections() == 0 for s in subs)
        or not got["status"]
    ):
        time.sleep(0.05)
    if not got["status"]:
        sys.exit("the detector never published its status")

    def play(fr):
        stamp = rospy.Time.from_sec(fr["stamp"])
        n = len(got["object_detected"])
        if "info" in fr:
            pub_i.publish(info(fr["info"], stamp))
        if "depth" in fr:
            pub_d.publish(image(fr["depth"], stamp, "camera_depth_optical"))
        time.sleep(0.05)
        pub_c.publish(image(fr["color"], stamp, "camera_color_optical"))
        t = time.time()
        while len(got["object_detected"]) == n:
            if time.time() - t > 30:
                sys.exit("no answer to the frame at %s" % fr["stamp"])
            time.sleep(0.01)
        time.sleep(0.2)  # the frame's other messages

    for fr in man["frames"]:
        play(fr)
    for bad in man["malformed"]:
        stamp = rospy.Time.from_sec(bad["stamp"])
        if bad["topic"] == "info":
            pub_i.publish(info(bad["info"], stamp))
        else:
            pub = pub_c if bad["topic"] == "color" else pub_d
            pub.publish(image(bad["image"], stamp, "bad"))
        time.sleep(0.2)
    # Alive after all that: the first frame again, with a new stamp.
    again = dict(man["frames"][0])
    again["stamp"] = man["again_stamp"]
    play(again)
    n = len(got["status"])
    t = time.time()
    while len(got["status"]) < n + 2 and time.time() - t < 10:
        time.sleep(0.05)
    with open(out_path, "w") as f:
        json.dump(got, f)


def stream_mode(man, out_path):
    topics = man["topics"]
    pub_c = rospy.Publisher(topics["color"], Image, queue_size=2)
    pub_pose = rospy.Publisher("/orb_slam3/pose_corrected", PoseStamped, queue_size=2)
    decoy = rospy.Publisher("/yolo_rs/xy", PointStamped, queue_size=10)
    fr = man["frames"][0]
    pose = man["pose"]
    rate = rospy.Rate(man.get("rate", 10))
    sent = 0
    while not rospy.is_shutdown():
        now = rospy.Time.now()
        p = PoseStamped()
        p.header = Header(stamp=now, frame_id="world")
        p.pose.position.x = pose["x"]
        p.pose.position.y = pose["y"]
        p.pose.orientation.z = pose["qz"]
        p.pose.orientation.w = pose["qw"]
        pub_pose.publish(p)
        m = image(fr["color"], now, "sign_camera_optical")
        pub_c.publish(m)
        d = PointStamped()
        d.header = Header(stamp=now, frame_id="left")
        d.point.x, d.point.y = 5.0, 5.0
        decoy.publish(d)
        sent += 1
        with open(out_path, "w") as f:
            json.dump({"sent": sent}, f)
        rate.sleep()


def main():
    man = load(sys.argv[1])
    rospy.init_node("camera_pub", anonymous=True, disable_signals=False)
    if man.get("mode") == "stream":
        stream_mode(man, sys.argv[2])
    else:
        detect_mode(man, sys.argv[2])


if __name__ == "__main__":
    main()
