<?xml version="1.0"?>
<package format="2">
  <name>canopy_ros1</name>
  <version>0.1.0</version>
  <description>
    canopy on ROS 1: the behavior-tree MainController and its skills as ROS
    nodes, gated skill nodes on the original stack's topics, and the built-in
    simulator as a ROS node. A thin wrapper: the nodes are the `canopy`
    binary (cargo install --path . in the canopy repository); see
    docs/ros1.md there.
  </description>
  <maintainer email="canopy@example.org">canopy</maintainer>
  <license>MIT OR Apache-2.0</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>apriltag_ros</exec_depend>
</package>
