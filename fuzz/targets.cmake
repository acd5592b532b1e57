# The sources and libraries of the fuzz targets other than CoLa-B and pcapng: the target's file
# plus the parser it drives (compiled in, so that it is instrumented), and the libraries for the
# rest. Shared by fuzz/CMakeLists.txt (libFuzzer) and fuzz/replay.cmake (the regression tests).
set(_fz ${PROJECT_SOURCE_DIR}/fuzz)
set(_src ${PROJECT_SOURCE_DIR})
set(stevedore_fuzz_scan_io_sources ${_fz}/scan_io_fuzz.cpp ${_src}/vision/io/ply.cpp
  ${_src}/vision/io/pcd.cpp ${_src}/vision/io/lzf.cpp ${_src}/vision/io/scan_io.cpp)
set(stevedore_fuzz_scan_io_libs stevedore_scan)
set(stevedore_fuzz_recording_sources ${_fz}/recording_fuzz.cpp ${_src}/record/recording.cpp
  ${_src}/record/crc32c.cpp)
set(stevedore_fuzz_recording_libs stevedore_record)
set(stevedore_fuzz_modbus_sources ${_fz}/modbus_fuzz.cpp ${_src}/plc/modbus_server.cpp
  ${_src}/plc/handshake.cpp ${_src}/plc/backend_worker.cpp)
set(stevedore_fuzz_modbus_libs stevedore_plc)
set(stevedore_fuzz_detect_params_sources ${_fz}/detect_params_fuzz.cpp
  ${_src}/vision/detect/detect_params.cpp)
set(stevedore_fuzz_detect_params_libs stevedore_vision)
set(stevedore_fuzz_cell_yaml_sources ${_fz}/cell_yaml_fuzz.cpp ${_src}/service/config_yaml.cpp
  ${_src}/service/config_fields.cpp ${_src}/service/config_validate.cpp
  ${_src}/record/detect_yaml.cpp)
set(stevedore_fuzz_cell_yaml_libs stevedore_record stevedore_plc stevedore_sensors stevedore_vision
  yaml-cpp)
