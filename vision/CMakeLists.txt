# vision/ knows nothing of gRPC, protobuf, Modbus or sockets; file I/O only for scans and pictures.
#
# stevedore_scan: the foundations, the scan model, its files and pictures, small geometry and
# the normal estimators, which the detection, the pose pieces and the segmenters all use.
add_library(stevedore_scan STATIC
  scan.cpp
  geometry.cpp
  io/lzf.cpp
  io/ply.cpp
  io/pcd.cpp
  io/scan_io.cpp
  io/png.cpp
  normals/normals.cpp
  normals/grid.cpp
  normals/organised.cpp
  normals/organised_radius.cpp
  normals/unorganised.cpp
  normals/normal_params.cpp
)
target_include_directories(stevedore_scan PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_scan PUBLIC stevedore_core stevedore_pcl ${OpenCV_LIBS}
  PRIVATE PNG::PNG)
stevedore_set_warnings(stevedore_scan)

# stevedore_vision: the box detection (vision/detect/, one stage a file, DetectBoxes the
# orchestrator), picks, evaluation against ground truth and the stage pictures.
add_library(stevedore_vision STATIC
  detect/pile_frame.cpp
  detect/projection.cpp
  detect/watershed.cpp
  detect/distance_transform.cpp
  detect/flooding.cpp
  detect/postprocess.cpp
  detect/postprocess_evidence.cpp
  detect/postprocess_thesis.cpp
  detect/regions.cpp
  detect/groove_split.cpp
  detect/face_merge.cpp
  detect/front_returns.cpp
  detect/range_walk.cpp
  detect/regrid.cpp
  detect/box_geometry.cpp
  detect/detect.cpp
  detect/detect_params.cpp
  picks.cpp
  box_eval.cpp
  pictures.cpp
)
target_link_libraries(stevedore_vision PUBLIC stevedore_scan stevedore_pose)
stevedore_set_warnings(stevedore_vision)
