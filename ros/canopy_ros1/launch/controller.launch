<!-- canopy in place of the original control stack on an existing robot:
     the MainController and every skill in one node. Remap canopy's topics
     onto the robot's and override skill parameters here.
       roslaunch canopy_ros1 controller.launch -->
<launch>
  <!-- More flags of canopy ros1 run (a tree file, the llm policy). -->
  <arg name="run_args" default=""/>
  <arg name="out" default="runs/ros1"/>
  <node pkg="canopy_ros1" type="canopy" name="canopy" output="screen" required="true"
        args="ros1 run --out $(arg out) $(arg run_args)">
    <!-- Remapping examples: the REAL base bridge listens on /cmd_vel; a
         robot whose SLAM publishes elsewhere: -->
    <remap from="/orb_slam3/pose_corrected" to="/orb_slam3/pose_corrected"/>
    <remap from="/cmd_vel" to="/cmd_vel"/>
    <!-- The REAL stack's 2-D detector and launch values. -->
    <param name="sign_source" value="center_point"/>
    <param name="wall_avoid/forward_speed" value="0.25"/>
    <param name="wall_avoid/rotation_speed" value="0.4"/>
    <param name="max_age/costmap" value="0.5"/>
  </node>
</launch>
