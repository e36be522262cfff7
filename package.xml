<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tiltrotor_ros</name>
  <version>0.1.0</version>
  <description>Cat-inspired gaits for a tilt-rotor (Shen &amp; Tsuchiya, Robotics 2022): ROS-free core, in-process engine, rclpy node graph, MCAP recording and offline evaluation.</description>
  <maintainer email="maintainers@example.org">tiltrotor_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every dependency of pyproject.toml, as a rosdep key. The python3-*-pip keys name packages
       only PyPI has, and rosdistro may not define them (nor python3-numba for every platform):
       rosdep install with -r or skip-keys, then pip install ".[test]" gives the rest. -->

  <!-- pyproject's build-system: setuptools (the license is in the table form setuptools 68,
       Ubuntu 24.04's, reads; pip's isolated build takes >= 77). -->
  <buildtool_depend version_gte="68">python3-setuptools</buildtool_depend>

  <!-- pyproject's dependencies -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <!-- the ros extra: rclpy and the message packages the nodes and the wire contract use -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <!-- the test extra; ament_index_python and rosidl_parser are imported by tests -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>python3-import-linter-pip</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <test_depend>python3-dask-pip</test_depend>
  <test_depend>python3-pyarrow-pip</test_depend>
  <test_depend>ament_index_python</test_depend>
  <test_depend>rosidl_parser</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
