<!-- Starts the filament_qc node: `ros2 launch launch-config/filament_qc.launch.xml design:=/path/wall.stl`.
     The node is the `filament-qc` binary (not a ROS package), so it is started as an executable
     with ROS arguments; parameters come from the same YAML file the replay uses. -->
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
