<launch>
  <!-- The whole pipeline: the canopy map (from a top-view image or a map_server YAML), the
       virtual scan of the low-altitude stream and the localization, in one nodelet manager.
         roslaunch canopy_mcl localization.launch map_image:=MAP.tif image:=/uav/image
       (a GeoTIFF carries its scale; another image takes map_resolution:=0.026, and a stream at
       another scale than the map's stream_resolution:=0.0157), then play a flight:
         rosbag play FLIGHT.bag  (image stream + odometry tf) -->
  <arg name="map_yaml" default="" doc="map_server YAML; leave empty to build the map from map_image"/>
  <arg name="map_image" default="" doc="top-view image to build the map from"/>
  <arg name="map_resolution" default="" doc="metres per pixel of map_image (empty: from its GeoTIFF georeference;
       an image without one is refused)"/>
  <arg name="image" default="image" doc="low-altitude sensor_msgs/Image stream"/>
  <arg name="scan_topic" default="scan" doc="the virtual canopy scan (rename it beside a real lidar's scan)"/>
  <arg name="map_topic" default="map" doc="the canopy map (rename it beside a navigation map); its metadata on MAP_TOPIC_metadata"/>
  <arg name="stream_resolution" default="" doc="metres per pixel of the stream (empty: the map's, for an
       orthophoto stream at the map's scale)"/>
  <arg name="origin" default="detect" doc="scan origin: detect (the vehicle's marker) or centre"/>
  <arg name="vehicle_pixel" default="vehicle_pixel" doc="the vehicle's pixel, where another node finds it"/>
  <arg name="camera" default="false" doc="true: the stream is a camera's (image + camera_info, its pose in tf)"/>
  <arg name="heading_source" default="auto" doc="the robot's heading in the stream: auto (marker, then tf),
       marker, tf (the two compass frames) or image_axes (the paper's vehicle, which never turns)"/>
  <arg name="robot_compass_frame" default="enu" doc="an ENU frame with the robot's frame under it in tf"/>
  <arg name="camera_compass_frame" default="" doc="an ENU frame with the camera's under it (empty: robot_compass_frame)"/>
  <arg name="colour_calibration" default="" doc="a later flight's colours put in the map image's: the file
       extract_canopies LATER --reference MAP --calibration-out writes (empty: the frames' own colours)"/>
  <arg name="perception_params" default="$(find canopy_mcl)/config/perception.yaml"/>
  <arg name="localization_params" default="$(find canopy_mcl)/config/localization.yaml"/>
  <arg name="heading" default="" doc="narrow (the paper's +-0.087 rad: a robot that starts facing the image's
       x axis) or full (+-pi, amcl's: an unknown heading): the global start's heading range over the parameters'
       (empty: the parameters' own; localization.yaml's is amcl's)"/>
  <arg name="fix" default="true" doc="publish amcl_fix (sensor_msgs/NavSatFix) for a georeferenced map"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="manager" default="canopy_mcl_manager"/>
  <arg name="map_nodelet" default="true" doc="false: no map node (canopy_map_server): another node publishes map"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <include file="$(find canopy_mcl)/launch/perception.launch">
    <arg name="map_yaml" value="$(arg map_yaml)"/>
    <arg name="map_image" value="$(arg map_image)"/>
    <arg name="map_resolution" value="$(arg map_resolution)"/>
    <arg name="image" value="$(arg image)"/>
    <arg name="scan_topic" value="$(arg scan_topic)"/>
    <arg name="map_topic" value="$(arg map_topic)"/>
    <arg name="stream_resolution" value="$(arg stream_resolution)"/>
    <arg name="origin" value="$(arg origin)"/>
    <arg name="camera" value="$(arg camera)"/>
    <arg name="vehicle_pixel" value="$(arg vehicle_pixel)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="robot_compass_frame" value="$(arg robot_compass_frame)"/>
    <arg name="camera_compass_frame" value="$(arg camera_compass_frame)"/>
    <arg name="colour_calibration" value="$(arg colour_calibration)"/>
    <arg name="params" value="$(arg perception_params)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="map_nodelet" value="$(arg map_nodelet)"/>
  </include>

  <node pkg="nodelet" type="nodelet" name="localization"
        args="load canopy_mcl/LocalizationNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg localization_params)"/>
      <rosparam if="$(eval heading != '')" command="load" file="$(find canopy_mcl)/config/heading_$(arg heading).yaml"/>
    <remap from="scan" to="$(arg scan_topic)"/>
    <remap from="map" to="$(arg map_topic)"/>
  </node>

  <!-- the pose on the Earth (NavSatFix) once the map node gives a georeference (a GeoTIFF's) -->
  <node if="$(arg fix)" pkg="canopy_mcl" type="pose_to_fix" name="pose_to_fix" output="screen"/>

  <!-- rviz on the map: the package's config with the view centred on the map, in this namespace -->
  <node if="$(arg rviz)" pkg="canopy_mcl" type="rviz_on_map" name="rviz">
    <remap from="map" to="$(arg map_topic)"/>
    <remap from="map_metadata" to="$(arg map_topic)_metadata"/>
    <remap from="scan" to="$(arg scan_topic)"/>
  </node>
</launch>
