<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>contact_state_estimator</name>
  <version>0.1.0</version>
  <description>
    Estimates which planar contact situations are compatible with a measured
    force/torque, using exact dual-plane domains of reaction wrenches under
    friction, geometric uncertainty and sensor resolution.
  </description>
  <maintainer email="maintainers@contact-state-estimator.invalid">contact_state_estimator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>contact_state_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- rosbags (for contact_state_replay / contact_state_tune) has no rosdep key: pip install rosbags -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <!-- highspy (the LP reference of the exactness tests) has no rosdep key: pip install highspy; the full
       list of test requirements is requirements/test.txt -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
