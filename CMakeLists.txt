cmake_minimum_required(VERSION 3.16)
project(canopy_mcl)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  roscpp nodelet pluginlib std_msgs std_srvs sensor_msgs nav_msgs geometry_msgs
  tf2 tf2_ros tf2_msgs tf2_geometry_msgs message_filters cv_bridge image_transport message_generation
  diagnostic_updater dynamic_reconfigure)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d ximgproc)
find_package(Eigen3 REQUIRED)
find_package(OpenMP REQUIRED)  # the filter's threads (LocalizerParams::threads)
find_package(yaml-cpp REQUIRED)
find_package(MRPT 2.5 REQUIRED COMPONENTS slam maps obs bayes poses)
# catkin has found the Python3 interpreter, which puts pybind11 in FindPython mode: it then
# needs the Development component too. Same interpreter as catkin's (Debian's /usr/bin/python3).
set(Python3_EXECUTABLE ${PYTHON_EXECUTABLE})
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(pybind11 REQUIRED)

catkin_python_setup()

add_message_files(FILES Canopy.msg CanopyArray.msg FilterStats.msg)
add_service_files(FILES Restart.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

# The exported headers include Eigen and MRPT's pose types (localizer.h), and the core links
# MRPT publicly: a package that depends on this one gets their include directories and
# libraries, as the plain paths catkin_package exports (MRPT gives imported targets only).
function(imported_closure target includes libraries)
  set(queue ${target})
  set(seen)
  set(inc)
  set(lib)
  while(queue)
    list(POP_FRONT queue t)
    if(NOT TARGET ${t} OR t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(dirs ${t} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(d IN LISTS dirs)
      if(d AND NOT d MATCHES "\\$<")
        list(APPEND inc ${d})
      endif()
    endforeach()
    get_target_property(location ${t} IMPORTED_LOCATION_NONE)
    if(location)
      list(APPEND lib ${location})
    endif()
    get_target_property(deps ${t} INTERFACE_LINK_LIBRARIES)
    if(deps)
      list(APPEND queue ${deps})
    endif()
  endwhile()
  list(REMOVE_DUPLICATES inc)
  list(REMOVE_DUPLICATES lib)
  set(${includes} ${inc} PARENT_SCOPE)
  set(${libraries} ${lib} PARENT_SCOPE)
endfunction()
imported_closure(mrpt::slam MRPT_INCLUDE_DIRS MRPT_LIBRARIES)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES canopy_mcl_core
  CATKIN_DEPENDS roscpp nodelet std_msgs sensor_msgs nav_msgs geometry_msgs message_runtime
  DEPENDS OpenCV EIGEN3 MRPT)

# ---- Core library: no ROS ----------------------------------------------------------------
add_library(canopy_mcl_core
  src/core/canopy_extractor.cpp
  src/core/colour_calibration.cpp
  src/core/crown_segmentation.cpp
  src/core/camera_ground.cpp
  src/core/camera_scan.cpp
  src/core/seeded_watershed.cpp
  src/core/valid_area.cpp
  src/core/virtual_scanner.cpp
  src/core/canopy_map.cpp
  src/core/whole_files.cpp
  src/core/likelihood_field.cpp
  src/core/beam_sum.cpp
  src/core/float_math.cpp
  src/core/localizer.cpp
  src/core/particle_weights.cpp
  src/core/free_space.cpp
  src/core/mrpt_filter.cpp
  src/core/sensor_model.cpp
  src/core/resampler.cpp
  src/core/global_start.cpp
  src/core/pose_estimator.cpp
  src/core/localizer_params.cpp
  src/core/extractor_params.cpp
  src/core/amcl_interface.cpp
  src/core/recovery.cpp
  src/core/kld_sampling.cpp
  src/core/particle_clusters.cpp
  src/core/path_planner.cpp
  src/core/simulated_run.cpp
  src/core/motion_model.cpp
  src/core/scale_calibration.cpp
  src/core/vehicle_detector.cpp
  src/core/scan_heading.cpp)
target_include_directories(canopy_mcl_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${OpenCV_INCLUDE_DIRS})
target_link_libraries(canopy_mcl_core PUBLIC ${OpenCV_LIBS} Eigen3::Eigen
  mrpt::slam mrpt::maps mrpt::obs mrpt::bayes mrpt::poses PRIVATE yaml-cpp OpenMP::OpenMP_CXX)
set_target_properties(canopy_mcl_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# calls between the library's own functions skip the PLT and may inline (-fPIC would keep them
# interposable): the same results, measured about 4 % less CPU on a trunks run (noisy host)
target_compile_options(canopy_mcl_core PRIVATE -O3 -fno-semantic-interposition)
# The beam sum's and the log's two versions (plain and AVX2) give the same bits only without fused
# multiply-adds.
set_source_files_properties(src/core/beam_sum.cpp src/core/float_math.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# ---- Python bindings: canopy_mcl._core -----------------------------------------------------
pybind11_add_module(_core src/bindings/core_module.cpp src/bindings/camera_bindings.cpp)
target_link_libraries(_core PRIVATE canopy_mcl_core)
set_target_properties(_core PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})

# ---- Nodelets: the ROS layer ---------------------------------------------------------------
add_library(canopy_mcl_nodelets
  src/nodelets/canopy_map_nodelet.cpp
  src/nodelets/canopy_mask_nodelet.cpp
  src/nodelets/localization_nodelet.cpp
  src/nodelets/virtual_scan_nodelet.cpp)
target_include_directories(canopy_mcl_nodelets PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(canopy_mcl_nodelets canopy_mcl_core ${catkin_LIBRARIES})
add_dependencies(canopy_mcl_nodelets ${PROJECT_NAME}_generate_messages_cpp)

# ---- Executables ---------------------------------------------------------------------------
catkin_install_python(PROGRAMS scripts/synthesize_orchard scripts/extract_canopies scripts/build_canopy_map
  scripts/canopy_map_server scripts/pose_to_fix scripts/rviz_on_map scripts/run_demo scripts/run_experiment scripts/play_experiment scripts/record_flight scripts/bag_metrics scripts/run_campaign scripts/report
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# ---- Install -------------------------------------------------------------------------------
install(TARGETS canopy_mcl_core canopy_mcl_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS _core LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---- Benchmarks (make bench) -------------------------------------------------------------
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_perception EXCLUDE_FROM_ALL bench/bench_perception.cpp)
  target_link_libraries(bench_perception canopy_mcl_core benchmark::benchmark)
  add_executable(bench_localizer EXCLUDE_FROM_ALL bench/bench_localizer.cpp)
  target_link_libraries(bench_localizer canopy_mcl_core benchmark::benchmark)
  target_include_directories(bench_localizer PRIVATE src/core)  # beam_sum.h: plain vs AVX2
  # the nodelets' message conversions: the chain as they run it
  add_executable(bench_live_chain EXCLUDE_FROM_ALL bench/bench_live_chain.cpp)
  target_include_directories(bench_live_chain PRIVATE ${catkin_INCLUDE_DIRS} src/nodelets)
  target_link_libraries(bench_live_chain canopy_mcl_core ${catkin_LIBRARIES} benchmark::benchmark)
endif()

# ---- Tests ---------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # The core's unit tests; those of its private parts (src/core/*.h) see that folder too.
  foreach(name canopy_extractor extractor_params crown_segmentation colour_calibration camera_ground virtual_scanner canopy_map
          vehicle_and_scale localizer_params simulated_run recovery localizer kld_sampling particle_clusters
          path_planner)
    catkin_add_gtest(test_${name} test/gtest/test_${name}.cpp)
    target_link_libraries(test_${name} canopy_mcl_core gtest_main)
  endforeach()
  foreach(name sensor_model resampler global_start free_space particle_weights pose_estimator motion_and_likelihood)
    catkin_add_gtest(test_${name} test/gtest/test_${name}.cpp)
    target_link_libraries(test_${name} canopy_mcl_core gtest_main)
    target_include_directories(test_${name} PRIVATE src/core)
  endforeach()
  # real data lives beside the project, never in it (shared/data/README.md)
  target_compile_definitions(test_localizer PRIVATE
    CANOPY_MCL_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
  # The ROS layer's: message conversions, the tf feed, the robot's frames, the lost-scan count.
  catkin_add_gtest(test_ros_conversions test/gtest/test_ros_conversions.cpp)
  target_include_directories(test_ros_conversions PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(test_ros_conversions canopy_mcl_core ${catkin_LIBRARIES} gtest_main)
  catkin_add_gtest(test_tf_feed test/gtest/test_tf_feed.cpp)
  target_include_directories(test_tf_feed PRIVATE ${catkin_INCLUDE_DIRS} src/nodelets)
  target_link_libraries(test_tf_feed ${catkin_LIBRARIES} gtest_main)
  catkin_add_gtest(test_robot_frames test/gtest/test_robot_frames.cpp)
  target_include_directories(test_robot_frames PRIVATE ${catkin_INCLUDE_DIRS} src/nodelets)
  target_link_libraries(test_robot_frames canopy_mcl_core ${catkin_LIBRARIES} gtest_main)
  catkin_add_gtest(test_scan_loss test/gtest/test_scan_loss.cpp)
  target_include_directories(test_scan_loss PRIVATE src/nodelets)
  target_link_libraries(test_scan_loss gtest_main)

  add_rostest(test/rostest/canopy_mask.test)
  add_rostest(test/rostest/perception.test)
  add_rostest(test/rostest/localization.test)
  add_rostest(test/rostest/bag_loop.test)
  add_rostest(test/rostest/turning_bag.test)
  add_rostest(test/rostest/turning_bag_real.test)
  add_rostest(test/rostest/amcl_params.test)
  add_rostest(test/rostest/restart.test)
  add_rostest(test/rostest/camera_bag.test)
endif()
