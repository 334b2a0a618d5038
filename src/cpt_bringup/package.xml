<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cpt_bringup</name>
  <version>0.1.0</version>
  <description>cpt command line and graph launcher: the mission's nodes as processes or one composed process, live view (Foxglove), relay and recorder nodes.</description>
  <maintainer email="cpt-dev@example.org">cpt developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cpt_interfaces</exec_depend>
  <exec_depend>cpt_ros</exec_depend>
  <exec_depend>cpt_sim</exec_depend>
  <exec_depend>cpt_behaviors</exec_depend>
  <exec_depend>cpt_declare</exec_depend>
  <exec_depend>cpt_peers</exec_depend>
  <exec_depend>cpt_vision</exec_depend>
  <exec_depend>cpt_viz</exec_depend>
  <exec_depend>cpt_mission</exec_depend>
  <exec_depend>cpt_bag</exec_depend>
  <exec_depend>cpt_experiments</exec_depend>
  <exec_depend>cpt_gym</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
