<library path="lib/libcanopy_mcl_nodelets">
  <class name="canopy_mcl/CanopyMaskNodelet" type="canopy_mcl::CanopyMaskNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Top-view image in, canopy mask out (paper Algorithm 1).</description>
  </class>
  <class name="canopy_mcl/CanopyMapNodelet" type="canopy_mcl::CanopyMapNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Canopy map from a top-view image or a map_server YAML: latched map, static_map.</description>
  </class>
  <class name="canopy_mcl/VirtualScanNodelet" type="canopy_mcl::VirtualScanNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Low-altitude image stream in, virtual canopy LaserScan out (paper Algorithm 2).</description>
  </class>
  <class name="canopy_mcl/LocalizationNodelet" type="canopy_mcl::LocalizationNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Monte Carlo localization on the canopy map, with ROS amcl's interface.</description>
  </class>
</library>
