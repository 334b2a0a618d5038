<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cpt_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP bags of cpt: write, read (also truncated files), repair, record, replay, render, offline re-declaration, QoS and schema.</description>
  <maintainer email="cpt-dev@example.org">cpt developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cpt_ros</exec_depend>
  <exec_depend>cpt_behaviors</exec_depend>
  <exec_depend>cpt_declare</exec_depend>
  <exec_depend>cpt_viz</exec_depend>
  <exec_depend>cpt_mission</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
