<?xml version="1.0"?>
<package format="3">
  <name>canopy_mcl</name>
  <version>0.2.0</version>
  <description>
    Canopy-based Monte Carlo localization of ground robots in orchards from top-view imagery
    (Shalev and Degani): a high-altitude UAV snapshot becomes a canopy map, a low-altitude video
    of the robot becomes virtual canopy laser scans, and MRPT's particle filter localizes the
    robot against the map without knowing where it started. Includes a synthetic orchard
    generator that serves as the default data set.
  </description>
  <maintainer email="canopy-mcl@example.org">canopy_mcl developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <!-- C++ core and nodelets -->
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>message_filters</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>
  <depend>diagnostic_updater</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>mrpt2</depend>
  <build_depend>libpcg-cpp-dev</build_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <!-- Python package and scripts -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslz4</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-gdal</exec_depend>
  <exec_depend>python3-pyproj</exec_depend>
  <test_depend>gdal-bin</test_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
