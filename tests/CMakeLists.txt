include(GoogleTest)

# stevedore_add_test(NAME SOURCES... LIBS libs...)
# Tests run from the project root; they find tests/data/real through
# tests/support/test_paths.hpp (tests/support: what tests and benchmarks share).
# The real recordings are what their sources published: their checksums must hold.
add_test(NAME real_data_checksums COMMAND sha256sum --check --quiet SHA256SUMS
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/data/real)
function(stevedore_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} stevedore_test_support GTest::gtest GTest::gmock
    GTest::gtest_main)
  stevedore_set_warnings(${name})
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

stevedore_add_test(core_param_table_test SOURCES core/param_table_test.cpp LIBS stevedore_vision)
stevedore_add_test(core_parallel_test SOURCES core/parallel_test.cpp LIBS stevedore_core)
stevedore_add_test(vision_scan_test SOURCES vision/scan_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_scan_io_test SOURCES vision/scan_io_test.cpp LIBS stevedore_vision pcl_io)
stevedore_add_test(vision_png_test SOURCES vision/png_test.cpp LIBS stevedore_vision opencv_imgcodecs)
stevedore_add_test(sim_simulator_test SOURCES sim/simulator_test.cpp LIBS stevedore_sim)
stevedore_add_test(sim_realism_test SOURCES sim/realism_test.cpp LIBS stevedore_sim)
stevedore_add_test(apps_cli_test SOURCES apps/cli_test.cpp LIBS stevedore_vision nlohmann_json::nlohmann_json
  opencv_imgcodecs)
add_dependencies(apps_cli_test stevedore stevedored)
target_compile_definitions(apps_cli_test PRIVATE STEVEDORE_VERSION="${PROJECT_VERSION}")
stevedore_add_test(apps_scan_heap_test SOURCES apps/scan_heap_test.cpp LIBS stevedore_scan_heap)
stevedore_add_test(sensors_cola_b_test SOURCES sensors/cola_b_test.cpp LIBS stevedore_sensors)
stevedore_add_test(sensors_lmd_scandata_test SOURCES sensors/lmd_scandata_test.cpp LIBS stevedore_sensors)
stevedore_add_test(sensors_pcapng_test SOURCES sensors/pcapng_test.cpp LIBS stevedore_sensors nlohmann_json::nlohmann_json)
stevedore_add_test(vision_segmenters_metrics_test SOURCES vision/segmenters_metrics_test.cpp LIBS stevedore_segmenters)
stevedore_add_test(vision_segmenters_registry_test SOURCES vision/segmenters_registry_test.cpp LIBS stevedore_segmenters)
stevedore_add_test(vision_segmenters_methods_test SOURCES vision/segmenters_methods_test.cpp LIBS stevedore_segmenters stevedore_sim)
stevedore_add_test(vision_normals_test SOURCES vision/normals_test.cpp LIBS stevedore_vision pcl_features pcl_search)
stevedore_add_test(vision_projection_test SOURCES vision/projection_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_pile_frame_test SOURCES vision/pile_frame_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_watershed_test SOURCES vision/watershed_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_regions_test SOURCES vision/regions_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_groove_split_test SOURCES vision/groove_split_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_face_merge_test SOURCES vision/face_merge_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_range_walk_test SOURCES vision/range_walk_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_front_returns_test SOURCES vision/front_returns_test.cpp LIBS
  stevedore_vision)
stevedore_add_test(vision_regrid_test SOURCES vision/regrid_test.cpp LIBS stevedore_sim
  stevedore_vision)
stevedore_add_test(vision_box_geometry_test SOURCES vision/box_geometry_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_box_eval_test SOURCES vision/box_eval_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_detect_test SOURCES vision/detect_test.cpp LIBS stevedore_sim stevedore_vision)
stevedore_add_test(vision_detect_bounds_test SOURCES vision/detect_bounds_test.cpp LIBS stevedore_sim
                   stevedore_vision)
stevedore_add_test(vision_detect_evidence_test SOURCES vision/detect_evidence_test.cpp LIBS stevedore_sim
  stevedore_vision stevedore_replay)
stevedore_add_test(vision_detect_realism_test SOURCES vision/detect_realism_test.cpp LIBS stevedore_sim
  stevedore_vision stevedore_replay)
stevedore_add_test(vision_segmenters_cli_test SOURCES vision/segmenters_cli_test.cpp LIBS stevedore_segmenters nlohmann_json::nlohmann_json)
add_dependencies(vision_segmenters_cli_test stevedore)
stevedore_add_test(vision_segmenters_pcl_test SOURCES vision/segmenters_pcl_test.cpp LIBS stevedore_segmenters stevedore_pcl_reference stevedore_pcl pcl_features pcl_filters pcl_segmentation pcl_sample_consensus pcl_search pcl_kdtree)
stevedore_add_test(vision_pose_orientation_test SOURCES vision/pose_orientation_test.cpp LIBS stevedore_pose)
stevedore_add_test(vision_pose_plane_fit_test SOURCES vision/pose_plane_fit_test.cpp LIBS stevedore_pose)
stevedore_add_test(vision_pose_rectangle_fit_test SOURCES vision/pose_rectangle_fit_test.cpp LIBS stevedore_pose)
stevedore_add_test(sensors_emulator_test SOURCES sensors/emulator_test.cpp LIBS stevedore_sensors_emulator stevedore_sim)
stevedore_add_test(sensors_driver_test SOURCES sensors/driver_test.cpp LIBS stevedore_sensors_emulator stevedore_sim)
stevedore_add_test(service_grpc_test SOURCES service/service_test.cpp LIBS stevedore_service stevedore_wire stevedore_sim stevedore_vision)
add_dependencies(service_grpc_test stevedored)
# The Python client: Debian's /usr/bin/python3 has python3-grpcio (a pyenv python may not).
add_test(NAME service_python_client
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/python_client_test.py ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(service_python_client PROPERTIES TIMEOUT 300)
# The README's ```sh blocks run verbatim (all but the setup block) against this build.
add_test(NAME readme_runs_verbatim
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(readme_runs_verbatim PROPERTIES TIMEOUT 300)
stevedore_add_test(service_tls_test SOURCES service/tls_test.cpp LIBS stevedore_proto)
add_dependencies(service_tls_test stevedored)
stevedore_add_test(service_config_test SOURCES service/config_test.cpp LIBS stevedore_service)
stevedore_add_test(service_parameters_doc_test SOURCES service/parameters_doc_test.cpp LIBS stevedore_service)
stevedore_add_test(service_systemd_unit_test SOURCES service/systemd_unit_test.cpp LIBS stevedore_service)
add_dependencies(service_systemd_unit_test stevedored)
stevedore_add_test(service_lms4000_source_test SOURCES service/lms4000_source_test.cpp LIBS stevedore_proto stevedore_sensors_emulator stevedore_sim stevedore_plc)
add_dependencies(service_lms4000_source_test stevedored)
stevedore_add_test(service_idle_clients_test SOURCES service/idle_clients_test.cpp LIBS stevedore_wire stevedore_sim)
add_dependencies(service_idle_clients_test stevedored)
stevedore_add_test(plc_codec_test SOURCES plc/codec_test.cpp LIBS stevedore_plc)
stevedore_add_test(plc_handshake_test SOURCES plc/handshake_test.cpp LIBS stevedore_plc)
stevedore_add_test(plc_detection_result_test SOURCES plc/detection_result_test.cpp LIBS stevedore_plc_detection)
stevedore_add_test(plc_modbus_server_test SOURCES plc/modbus_server_test.cpp LIBS stevedore_plc)
add_executable(plc_test_server plc/plc_test_server.cpp)
target_link_libraries(plc_test_server PRIVATE stevedore_plc stevedore_test_support)
stevedore_set_warnings(plc_test_server)
stevedore_add_test(plc_cli_test SOURCES plc/plc_cli_test.cpp LIBS stevedore_plc nlohmann_json::nlohmann_json)
add_dependencies(plc_cli_test stevedore plc_test_server)
# Debian's python3-pymodbus as the PLC against the real server (/usr/bin/python3 has it).
add_test(NAME plc_pymodbus_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/plc/pymodbus_plc_test.py $<TARGET_FILE:plc_test_server>)
set_tests_properties(plc_pymodbus_test PROPERTIES TIMEOUT 120)
stevedore_add_test(plc_torn_block_test SOURCES plc/torn_block_test.cpp LIBS stevedore_plc)
stevedore_add_test(plc_modbus_push_test SOURCES plc/modbus_push_test.cpp LIBS stevedore_plc)
stevedore_add_test(record_recording_test SOURCES record/recording_test.cpp LIBS stevedore_record)
stevedore_add_test(record_recorder_test SOURCES record/recorder_test.cpp LIBS stevedore_record)
stevedore_add_test(record_crash_test SOURCES record/crash_test.cpp LIBS stevedore_record)
stevedore_add_test(apps_replay_cli_test SOURCES apps/replay_cli_test.cpp LIBS stevedore_record stevedore_sim nlohmann_json::nlohmann_json)
add_dependencies(apps_replay_cli_test stevedore)
stevedore_add_test(record_detect_yaml_test SOURCES record/detect_yaml_test.cpp LIBS stevedore_record)
stevedore_add_test(vision_pose_refine_test SOURCES vision/pose_refine_test.cpp LIBS stevedore_pose)
stevedore_add_test(vision_picks_test SOURCES vision/picks_test.cpp LIBS stevedore_vision)
stevedore_add_test(service_plc_bridge_test SOURCES service/plc_bridge_test.cpp LIBS stevedore_proto stevedore_plc)
add_dependencies(service_plc_bridge_test stevedored)
stevedore_add_test(service_record_replay_test SOURCES service/record_replay_test.cpp LIBS stevedore_proto stevedore_record)
add_dependencies(service_record_replay_test stevedored stevedore)
# The replay library without the command (tests/apps/replay_cli_test.cpp tests the command).
stevedore_add_test(replay_compare_test SOURCES replay/compare_test.cpp LIBS stevedore_replay)
stevedore_add_test(replay_report_test SOURCES replay/report_test.cpp LIBS stevedore_replay nlohmann_json::nlohmann_json)
stevedore_add_test(replay_test SOURCES replay/replay_test.cpp LIBS stevedore_replay)
stevedore_add_test(apps_replay_plc_test SOURCES apps/replay_plc_test.cpp LIBS stevedore_plc stevedore_record nlohmann_json::nlohmann_json)
add_dependencies(apps_replay_plc_test stevedore)
include(${PROJECT_SOURCE_DIR}/fuzz/replay.cmake)
add_subdirectory(deploy)

# A typed reflection client (tests/proto/reflection_client.proto) for the reflection test.
set(reflection_gen ${CMAKE_CURRENT_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${reflection_gen})
add_custom_command(
  OUTPUT ${reflection_gen}/reflection_client.pb.cc ${reflection_gen}/reflection_client.pb.h
         ${reflection_gen}/reflection_client.grpc.pb.cc ${reflection_gen}/reflection_client.grpc.pb.h
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR}/proto --cpp_out=${reflection_gen}
          --grpc_out=${reflection_gen} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          reflection_client.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/reflection_client.proto
  COMMENT "protoc (C++) tests/proto/reflection_client.proto" VERBATIM)
add_library(stevedore_test_reflection_client STATIC ${reflection_gen}/reflection_client.pb.cc
  ${reflection_gen}/reflection_client.grpc.pb.cc)
target_include_directories(stevedore_test_reflection_client SYSTEM PUBLIC ${reflection_gen})
target_link_libraries(stevedore_test_reflection_client PUBLIC protobuf::libprotobuf gRPC::grpc++)
stevedore_add_test(service_reflection_test SOURCES service/reflection_test.cpp
  LIBS stevedore_proto stevedore_test_reflection_client)
add_dependencies(service_reflection_test stevedored)
