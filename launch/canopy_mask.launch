<launch>
  <!-- Canopy mask of a top-view image stream (paper Algorithm 1), e.g. to tune the HSV band on
       a bag:  roslaunch canopy_mcl canopy_mask.launch image:=/uav/camera/image_raw resolution:=0.0157
       Publishes canopy_mask (mono8) beside the image topic's namespace. -->
  <arg name="image" default="image" doc="sensor_msgs/Image topic (bgr8, rgb8, bgra8, rgba8)"/>
  <arg name="resolution" default="0.026" doc="metres per pixel of the images"/>
  <arg name="params" default="$(find canopy_mcl)/config/canopy_extraction.yaml"/>
  <arg name="manager" default="canopy_mcl_manager"/>
  <arg name="start_manager" default="true"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)"
        args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="canopy_mask"
        args="load canopy_mcl/CanopyMaskNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="resolution" value="$(arg resolution)"/>
    <remap from="image" to="$(arg image)"/>
  </node>
</launch>
