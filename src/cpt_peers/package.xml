<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cpt_peers</name>
  <version>0.1.0</version>
  <description>Peer plume-tracing strategies of cpt for benchmarking against the paper's: surge-cast, surge-spiral, infotaxis, a particle filter.</description>
  <maintainer email="cpt-dev@example.org">cpt developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cpt_ros</exec_depend>
  <exec_depend>cpt_behaviors</exec_depend>
  <exec_depend>cpt_declare</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
