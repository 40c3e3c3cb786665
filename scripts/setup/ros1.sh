#!/usr/bin/env bash
# Installs Debian's ROS 1 (Noetic-era) master, tools, rospy and the message
# packages the ROS 1 bridge tests use. Idempotent: does nothing when every
# tool and module is already there. Needs root (or sudo) and an apt mirror.
set -euo pipefail

PKGS=(
    python3-rosmaster python3-rostopic python3-rospy python3-roslaunch
    python3-rosnode python3-rosparam python3-rosgraph python3-genpy python3-genmsg
    python3-std-msgs python3-geometry-msgs python3-nav-msgs python3-sensor-msgs
    python3-visualization-msgs python3-rosgraph-msgs python3-actionlib-msgs
    ros-std-msgs ros-geometry-msgs ros-nav-msgs ros-sensor-msgs
    ros-visualization-msgs ros-rosgraph-msgs ros-actionlib-msgs
)

have_all() {
    command -v rosmaster >/dev/null 2>&1 || return 1
    command -v roslaunch >/dev/null 2>&1 || return 1
    command -v rostopic >/dev/null 2>&1 || return 1
    /usr/bin/python3 -c 'import rospy, genpy, genmsg, std_msgs.msg, geometry_msgs.msg, nav_msgs.msg, sensor_msgs.msg, visualization_msgs.msg, rosgraph_msgs.msg, actionlib_msgs.msg' \
        >/dev/null 2>&1 || return 1
}

if have_all; then
    echo "ros1: Debian ROS 1 tools already installed"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
        echo "error: installing ROS 1 packages needs root (or sudo)" >&2
        exit 2
    fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${PKGS[@]}" >/dev/null
if ! have_all; then
    echo "error: the ROS 1 packages were installed but rosmaster/rospy still do not work" >&2
    exit 1
fi
echo "ros1: installed $(command -v rosmaster)"
