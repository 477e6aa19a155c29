<launch>
  <!-- Perception in one nodelet manager: the canopy map (latched map + static_map, from a
       top-view image or a map_server YAML) and the virtual canopy scan of an image stream.
         roslaunch canopy_mcl perception.launch map_image:=snapshot_00.jpg map_resolution:=0.026 \
                   image:=/uav/image stream_resolution:=0.0157
       or with a map YAML:  map_yaml:=canopy_map.yaml -->
  <arg name="map_yaml" default="" doc="map_server YAML; leave empty to build the map from map_image"/>
  <arg name="map_image" default="" doc="top-view image to build the map from"/>
  <arg name="map_resolution" default="0.026" doc="metres per pixel of map_image"/>
  <arg name="image" default="image" doc="low-altitude sensor_msgs/Image stream"/>
  <arg name="stream_resolution" default="0.0157" doc="metres per pixel of the stream"/>
  <arg name="params" default="$(find canopy_mcl)/config/perception.yaml"/>
  <arg name="origin" default="detect" doc="detect (the vehicle's marker) or centre"/>
  <arg name="heading_source" default="auto" doc="auto, marker, tf or image_axes (config/perception.yaml)"/>
  <arg name="robot_compass_frame" default="enu" doc="an ENU frame with the robot's frame under it in tf"/>
  <arg name="camera_compass_frame" default="" doc="an ENU frame with the camera's under it (empty: robot_compass_frame)"/>
  <arg name="manager" default="canopy_mcl_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="map_nodelet" default="true" doc="false: no CanopyMapNodelet, another node publishes map"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)"
        args="manager" output="screen"/>

  <!-- required: a map that cannot be loaded ends the launch with the error, as map_server's does -->
  <node if="$(arg map_nodelet)" pkg="nodelet" type="nodelet" name="canopy_map" required="true"
        args="load canopy_mcl/CanopyMapNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="map_yaml" value="$(arg map_yaml)"/>
    <param name="image" value="$(arg map_image)"/>
    <param name="resolution" value="$(arg map_resolution)"/>
    <param name="frame_id" value="map"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="virtual_scan"
        args="load canopy_mcl/VirtualScanNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="resolution" value="$(arg stream_resolution)"/>
    <param name="origin" value="$(arg origin)"/>
    <param name="heading_source" value="$(arg heading_source)"/>
    <param name="robot_compass_frame" value="$(arg robot_compass_frame)"/>
    <param name="camera_compass_frame" value="$(arg camera_compass_frame)"/>
    <remap from="image" to="$(arg image)"/>
  </node>
</launch>
