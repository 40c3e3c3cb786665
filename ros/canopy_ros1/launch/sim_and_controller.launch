<!-- The whole stack on one machine: the built-in simulator as a ROS node
     (publishing /clock) and canopy's MainController with every skill in one
     node, on sim time.
       roslaunch canopy_ros1 sim_and_controller.launch speed:=5 order:="2 hamburgers"
     then start it: rostopic pub -1 /activate_main_controller std_msgs/Int32 1
     lockstep:=true: /clock advances only as the controller ticks, as fast as
     both nodes go (speed is ignored), and the same seed gives the same run;
     start_active:=true starts without the gate message. -->
<launch>
  <arg name="speed" default="1.0"/>
  <arg name="lockstep" default="false"/>
  <arg name="start_active" default="false"/>
  <arg name="seed" default="1"/>
  <!-- More flags of canopy ros1 sim (a world file, faults). -->
  <arg name="sim_args" default=""/>
  <arg name="order" default="3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine"/>
  <arg name="out" default="runs/ros1"/>
  <param name="/use_sim_time" value="true"/>
  <node unless="$(arg lockstep)" pkg="canopy_ros1" type="canopy" name="canopy_sim" output="screen" required="false"
        args="ros1 sim --speed $(arg speed) --seed $(arg seed) $(arg sim_args)"/>
  <node if="$(arg lockstep)" pkg="canopy_ros1" type="canopy" name="canopy_sim" output="screen" required="false"
        args="ros1 sim --lockstep --seed $(arg seed) $(arg sim_args)"/>
  <node pkg="canopy_ros1" type="canopy" name="canopy" output="screen" required="true"
        args="ros1 run --order '$(arg order)' --out $(arg out)">
    <param name="start_active" value="$(arg start_active)"/>
  </node>
</launch>
