# rosdep rules for the keys in package.xml that rosdep's default sources do not have (Debian and
# Ubuntu package them under these names). Add them once:
#   echo "yaml file://$(pwd)/rosdep/canopy_mcl.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-canopy_mcl.list
#   rosdep update
# then `rosdep install --from-paths src -i` resolves every dependency of the package.
libpcg-cpp-dev:
  debian: [libpcg-cpp-dev]
  ubuntu: [libpcg-cpp-dev]
python3-dask:
  debian: [python3-dask]
  ubuntu: [python3-dask]
python3-distributed:
  debian: [python3-distributed]
  ubuntu: [python3-distributed]
