<!-- Starts the filament_qc node from a checkout, without installing the ROS package:
       ros2 launch launch-config/filament_qc_checkout.launch.xml design:=/path/wall.stl binary:=target/release/filament-qc
     The node is started as a plain process (<executable>) with ROS arguments, so it does not
     take the namespace, remaps or parameters of a launch file that includes this one; for that,
     build the package with colcon and use filament_qc.launch.xml (docs/node.md). Parameters
     come from the same YAML file the replay uses. -->
<launch>
  <arg name="design" description="Design mesh (STL/OBJ/PLY, metres, design frame)"/>
  <arg name="params" default="$(dirname)/filament_qc.yaml" description="ROS 2 params file"/>
  <arg name="namespace" default="/" description="Node namespace"/>
  <arg name="scan" default="/scan" description="PointCloud2 topic of the scanner"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="binary" default="filament-qc" description="Path of the filament-qc executable"/>
  <executable
      cmd="$(var binary) node --design $(var design) --ros-args --params-file $(var params) -r __ns:=$(var namespace) -r /scan:=$(var scan) -p use_sim_time:=$(var use_sim_time)"
      name="filament_qc" output="screen"/>
</launch>
