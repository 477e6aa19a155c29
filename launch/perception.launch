<launch>
  <!-- Perception: the canopy map (latched map + static_map, from a top-view image or a
       map_server YAML) and the virtual canopy scan of an image stream (a nodelet).
         roslaunch canopy_mcl perception.launch map_image:=snapshot_00.jpg map_resolution:=0.026 \
                   image:=/uav/image stream_resolution:=0.0157
       or with a map YAML:  map_yaml:=canopy_map.yaml -->
  <arg name="map_yaml" default="" doc="map_server YAML; leave empty to build the map from map_image"/>
  <arg name="map_image" default="" doc="top-view image to build the map from"/>
  <arg name="map_resolution" default="" doc="metres per pixel of map_image (empty: from its GeoTIFF georeference;
       an image without one is refused)"/>
  <arg name="image" default="image" doc="low-altitude sensor_msgs/Image stream"/>
  <arg name="scan_topic" default="scan" doc="the virtual canopy scan (rename it beside a real lidar's scan)"/>
  <arg name="map_topic" default="map" doc="the canopy map (rename it beside a navigation map); its metadata on MAP_TOPIC_metadata"/>
  <arg name="stream_resolution" default="" doc="metres per pixel of the stream (empty: the map's, for an
       orthophoto stream at the map's scale)"/>
  <arg name="params" default="$(find canopy_mcl)/config/perception.yaml"/>
  <arg name="origin" default="detect" doc="detect (the vehicle's marker) or centre"/>
  <arg name="vehicle_pixel" default="vehicle_pixel" doc="geometry_msgs/PointStamped: the vehicle's pixel, where
       another node finds it (over origin detection)"/>
  <arg name="camera" default="false" doc="true: the stream is a camera's (image + camera_info, its pose in tf
       camera_compass_frame -> the image's frame), resampled onto the crowns' plane around the vehicle"/>
  <arg name="heading_source" default="auto" doc="auto, marker, tf or image_axes (config/perception.yaml)"/>
  <arg name="robot_compass_frame" default="enu" doc="an ENU frame with the robot's frame under it in tf"/>
  <arg name="camera_compass_frame" default="" doc="an ENU frame with the camera's under it (empty: robot_compass_frame)"/>
  <arg name="colour_calibration" default="" doc="a later flight's colours put in the map image's: the file
       extract_canopies LATER --reference MAP --calibration-out writes (empty: the frames' own colours)"/>
  <arg name="manager" default="canopy_mcl_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="map_nodelet" default="true" doc="false: no map node (canopy_map_server): another node publishes map"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)"
        args="manager" output="screen"/>

  <!-- required: a map that cannot be loaded ends the launch with the error, as map_server's does.
       A process of its own (canopy_map_server), not a nodelet in the manager: a nodelet whose
       load fails leaves the manager to abort at shutdown. It serves a map YAML as
       CanopyMapNodelet does, and an image as build_canopy_map reads it (a GeoTIFF's scale and
       no-data). -->
  <node if="$(arg map_nodelet)" pkg="canopy_mcl" type="canopy_map_server" name="canopy_map"
        required="true" output="screen">
    <rosparam if="$(eval map_yaml == '')" command="load" file="$(arg params)"/>
    <param name="image" value="$(arg map_image)"/>
    <param name="map_yaml" value="$(arg map_yaml)"/>
    <param if="$(eval map_resolution != '' and map_yaml == '')" name="resolution" value="$(arg map_resolution)"/>
    <param name="frame_id" value="map"/>
    <remap from="map" to="$(arg map_topic)"/>
    <remap from="map_metadata" to="$(arg map_topic)_metadata"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="virtual_scan"
        args="load canopy_mcl/VirtualScanNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param if="$(eval stream_resolution != '')" name="resolution" value="$(arg stream_resolution)"/>
    <param name="origin" value="$(arg origin)"/>
    <param name="camera" value="$(arg camera)"/>
    <param name="heading_source" value="$(arg heading_source)"/>
    <param name="robot_compass_frame" value="$(arg robot_compass_frame)"/>
    <param name="camera_compass_frame" value="$(arg camera_compass_frame)"/>
    <param name="colour_calibration" value="$(arg colour_calibration)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="vehicle_pixel" to="$(arg vehicle_pixel)"/>
    <remap from="scan" to="$(arg scan_topic)"/>
    <remap from="map_metadata" to="$(arg map_topic)_metadata"/>
  </node>
</launch>
