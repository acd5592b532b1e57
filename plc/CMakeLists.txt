# The PLC bridge (issue 7): register map, codec, handshake and the Modbus TCP server/client.
# An adapter layer: depends on vision (status, pose conventions) and libmodbus, never on gRPC.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
add_library(stevedore_plc STATIC
  register_map.cpp
  codec.cpp
  handshake.cpp
  backend_worker.cpp
  modbus_server.cpp
  modbus_push_client.cpp
  detection_result.cpp
)
target_include_directories(stevedore_plc PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_plc PUBLIC stevedore_pose stevedore_vision Eigen3::Eigen PkgConfig::MODBUS
  Threads::Threads)
stevedore_set_warnings(stevedore_plc)
