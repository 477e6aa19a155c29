<launch>
  <!-- One experiment through the live ROS path: the two instances of the paper side by side
       (namespaces canopies and trunks, one LocalizationNodelet each, paper parameters), fed by
       play_experiment in simulated time, faster than real time. Results as run_experiment's.
       Neither instance broadcasts map -> odom (two parents for odom); their frames are
       canopies/map and trunks/map. -->
  <arg name="map_image"/>
  <arg name="tracking_image"/>
  <arg name="resolution" default="0.026"/>
  <arg name="trajectory" default="wide_passage"/>
  <arg name="repetitions" default="3"/>
  <arg name="seed" default="1"/>
  <arg name="rate_factor" default="10"/>
  <arg name="registration" default="auto"/>
  <arg name="instances" default="canopies,trunks" doc="the instances to play (both run regardless)"/>
  <arg name="out"/>
  <arg name="params" default="$(find canopy_mcl)/config/localization.yaml"/>
  <arg name="vehicle" default="omni" doc="omni (the paper's, heading 0) or diff (a differential-drive robot that
       turns; the filters' odom_model_type then diff-corrected)"/>
  <arg name="heading" default="narrow" doc="narrow (the paper's +-0.087 rad, as run_experiment) or full (+-pi,
       amcl's: an unknown heading): the global start's heading range over the parameters' (empty: the parameters' own)"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="nodelet" type="nodelet" name="experiment_manager" args="manager" output="screen"/>
  <group ns="canopies">
    <node pkg="nodelet" type="nodelet" name="localization" output="screen"
          args="load canopy_mcl/LocalizationNodelet /experiment_manager">
      <rosparam command="load" file="$(arg params)"/>
      <rosparam if="$(eval heading != '')" command="load" file="$(find canopy_mcl)/config/heading_$(arg heading).yaml"/>
      <param name="global_frame_id" value="canopies/map"/>
      <param name="tf_broadcast" value="false"/>
      <param name="seed" value="$(arg seed)"/>
      <param if="$(eval vehicle == 'diff')" name="odom_model_type" value="diff-corrected"/>
    </node>
  </group>
  <group ns="trunks">
    <node pkg="nodelet" type="nodelet" name="localization" output="screen"
          args="load canopy_mcl/LocalizationNodelet /experiment_manager">
      <rosparam command="load" file="$(arg params)"/>
      <rosparam if="$(eval heading != '')" command="load" file="$(find canopy_mcl)/config/heading_$(arg heading).yaml"/>
      <param name="global_frame_id" value="trunks/map"/>
      <param name="tf_broadcast" value="false"/>
      <param name="seed" value="$(arg seed)"/>
      <param if="$(eval vehicle == 'diff')" name="odom_model_type" value="diff-corrected"/>
    </node>
  </group>
  <node pkg="canopy_mcl" type="play_experiment" name="player" output="screen" required="true">
    <param name="map_image" value="$(arg map_image)"/>
    <param name="tracking_image" value="$(arg tracking_image)"/>
    <param name="resolution" value="$(arg resolution)"/>
    <param name="trajectory" value="$(arg trajectory)"/>
    <param name="vehicle" value="$(arg vehicle)"/>
    <param name="repetitions" value="$(arg repetitions)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="rate_factor" value="$(arg rate_factor)"/>
    <param name="registration" value="$(arg registration)"/>
    <param name="instances" value="$(arg instances)"/>
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
