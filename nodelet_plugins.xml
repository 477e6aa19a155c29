<library path="lib/libcanopy_mcl_nodelets">
  <class name="canopy_mcl/CanopyMaskNodelet" type="canopy_mcl::CanopyMaskNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Top-view image in, canopy mask out (paper Algorithm 1).</description>
  </class>
</library>
