# The algorithm core. Knows nothing of gRPC, protobuf, Modbus or sockets; file I/O only for scans.
add_library(stevedore_vision STATIC
  status.cpp
  scan.cpp
  io/lzf.cpp
  io/ply.cpp
  io/pcd.cpp
  io/scan_io.cpp
  io/png.cpp
  geometry.cpp
  normals.cpp
  pile_frame.cpp
  projection.cpp
  watershed.cpp
  postprocess.cpp
  groove_split.cpp
  detect.cpp
  detect_params.cpp
  box_eval.cpp
  pictures.cpp
  picks.cpp
  pose/orientation.cpp
  pose/plane_fit.cpp
  pose/rectangle_fit.cpp
  pose/refine.cpp
  pose/depth.cpp
)
target_include_directories(stevedore_vision PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_vision PUBLIC stevedore_pcl ${OpenCV_LIBS} Threads::Threads PRIVATE PNG::PNG)
# Issue 4: DetectBoxes refines every face with the pose pieces (Ceres), so they are built here;
# stevedore_pose (vision/pose) stays as a name for code that links only them.
find_package(Ceres 2.1 REQUIRED)
target_link_libraries(stevedore_vision PUBLIC Ceres::ceres)
stevedore_set_warnings(stevedore_vision)
