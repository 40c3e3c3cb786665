#!/usr/bin/env bash
# Generates the Python classes of the bridge's apriltag_ros messages with
# Debian's genpy (apriltag_ros is not packaged in Debian), into $1.
set -euo pipefail
out="$1"; msg="$(cd "$(dirname "$0")/../../bridge-ros1/msg" && pwd)"
mkdir -p "$out/apriltag_ros/msg"
touch "$out/apriltag_ros/__init__.py"
for f in AprilTagDetection AprilTagDetectionArray; do
    /usr/bin/python3 /usr/lib/genpy/genmsg_py.py -p apriltag_ros \
        -Iapriltag_ros:"$msg/apriltag_ros/msg" -Igeometry_msgs:"$msg/geometry_msgs/msg" \
        -Istd_msgs:"$msg/std_msgs/msg" -o "$out/apriltag_ros/msg" "$msg/apriltag_ros/msg/$f.msg"
done
/usr/bin/python3 /usr/lib/genpy/genmsg_py.py --initpy -p apriltag_ros -o "$out/apriltag_ros/msg"
