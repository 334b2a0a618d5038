<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cpt_vision</name>
  <version>0.1.0</version>
  <description>Source-Verification of cpt: fuzzy colour segmentation of camera images.</description>
  <maintainer email="cpt-dev@example.org">cpt developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>cpt_interfaces</exec_depend>
  <exec_depend>cpt_ros</exec_depend>
  <exec_depend>cpt_sim</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
