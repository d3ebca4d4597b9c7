<!-- Starts the filament_qc node of the installed ROS package (colcon build, docs/node.md):
       ros2 launch filament_qc filament_qc.launch.xml design:=/path/wall.stl scan:=/tls/points [rviz:=true]
     It is a launch_ros <node>, so a launch file that includes this one can move it with
     <push-ros-namespace>, remap its topics with <remap> and set parameters with <set_parameter>.
     Installed into share/filament_qc/ beside filament_qc.yaml; from a checkout without
     installing, use filament_qc_checkout.launch.xml. -->
<launch>
  <arg name="design" description="Design mesh (STL/OBJ/PLY, metres, design frame)"/>
  <arg name="params" default="$(dirname)/filament_qc.yaml" description="ROS 2 params file"/>
  <!-- Empty (not "/"): an absolute namespace here would override a pushed one. -->
  <arg name="namespace" default="" description="Node namespace, relative to any pushed namespace"/>
  <arg name="scan" default="/scan" description="PointCloud2 topic of the scanner"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="rviz" default="false" description="Also start RViz 2 with filament_qc.rviz"/>
  <node pkg="filament_qc" exec="filament-qc" name="filament_qc" namespace="$(var namespace)"
        args="node --design $(var design)" output="screen">
    <param from="$(var params)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
    <remap from="/scan" to="$(var scan)"/>
  </node>
  <node pkg="rviz2" exec="rviz2" name="rviz2" args="-d $(dirname)/filament_qc.rviz" if="$(var rviz)"/>
</launch>
