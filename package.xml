<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cdpr_workspace</name>
  <version>0.1.0</version>
  <description>Real-time wrench-closure translational workspace of cable-driven parallel robots: boundary polynomials, closed-form hull, volume and signed distance, as a ROS 2 node.</description>
  <maintainer email="cdpr-workspace@example.com">cdpr_workspace developers</maintainer>
  <license>Apache-2.0</license>

  <!-- The interfaces are the second package of this repository, in msg_defs/. colcon and rosdep stop
       descending at this package.xml, so both paths are named to them (colcon's base-paths, rosdep's
       from-paths): see docs/notes/ros.md. -->
  <depend>cdpr_workspace_msgs</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-trimesh-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
