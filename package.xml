<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The node as a ROS 2 package, built by colcon (colcon-ros-cargo) with cargo-ament-build.
     <name> must equal the Cargo package name, because cargo-ament-build names lib/<name>/ and
     share/<name>/ after Cargo.toml (tests/ros_package.rs checks both). msg/ is the separate
     interface package filament_qc_msgs. -->
<package format="3">
  <name>filament_qc</name>
  <version>0.1.0</version>
  <description>Filament extraction and print-quality inspection of shotcrete 3D-printed walls from terrestrial laser scans: a ROS 2 node (pure Rust) and an offline replay.</description>
  <maintainer email="filament-qc@example.invalid">filament-qc</maintainer>
  <license>Apache-2.0</license>

  <!-- The node needs no ROS library to build or run (its messages are serde mirrors); those who
       subscribe to its outputs need the message definitions. -->
  <exec_depend>filament_qc_msgs</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
