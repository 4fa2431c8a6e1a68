<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flexlink_estimation</name>
  <version>0.1.0</version>
  <description>Kalman filter of a flexible-link arm's full state, and the estimator node.</description>
  <maintainer email="flexlink-dev@example.com">flexlink developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>flexlink_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>flexlink_msgs_py</exec_depend>


  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-filterpy-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
