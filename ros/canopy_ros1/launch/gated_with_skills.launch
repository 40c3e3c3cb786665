<!-- The original deployment shape, entirely on canopy: the gated
     MainController (trees/ros1/main_controller_gated.yaml) and one node per
     skill on the original topics. Replace any skill node by the authors'
     Python node to run the two side by side.
       roslaunch canopy_ros1 gated_with_skills.launch tree:=/path/to/canopy/trees/ros1/main_controller_gated.yaml -->
<launch>
  <arg name="tree"/>
  <arg name="order_file" default="/tmp/target_object_grasping.json"/>
  <arg name="sim" default="true"/>
  <!-- With the simulator: /clock advances only as the controller ticks. -->
  <arg name="lockstep" default="false"/>
  <param name="/use_sim_time" value="$(arg sim)"/>
  <node if="$(eval sim and not lockstep)" pkg="canopy_ros1" type="canopy" name="canopy_sim" output="screen" args="ros1 sim"/>
  <node if="$(eval sim and lockstep)" pkg="canopy_ros1" type="canopy" name="canopy_sim" output="screen" args="ros1 sim --lockstep"/>
  <node pkg="canopy_ros1" type="canopy" name="local_map_wall_avoider" args="ros1 skill wall-avoider"/>
  <node pkg="canopy_ros1" type="canopy" name="apriltag_approach" args="ros1 skill apriltag-approacher"/>
  <node pkg="canopy_ros1" type="canopy" name="semantic_mapper_node" args="ros1 skill semantic-mapping --order-file $(arg order_file)"/>
  <node pkg="canopy_ros1" type="canopy" name="pre_entering_node" args="ros1 skill pre-entering"/>
  <node pkg="canopy_ros1" type="canopy" name="entering_store_node" args="ros1 skill entering-store"/>
  <node pkg="canopy_ros1" type="canopy" name="object_approaching_grasping_node" args="ros1 skill object-grasping --order-file $(arg order_file)"/>
  <node pkg="canopy_ros1" type="canopy" name="object_pickup_controller" args="ros1 skill object-pickup"/>
  <node pkg="canopy_ros1" type="canopy" name="main_controller_node" output="screen" required="true"
        args="ros1 run --tree $(arg tree)"/>
</launch>
