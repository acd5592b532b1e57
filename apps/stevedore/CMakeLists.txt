# The command-line tool: a thin main that dispatches to one file per subcommand.
add_executable(stevedore
  main.cpp
  cli.cpp
  cmd_demo.cpp
  cmd_detect.cpp
  cmd_eval.cpp
  cmd_info.cpp
  detect_json.cpp
  cmd_simulate.cpp
  cmd_lms4000_decode.cpp
  cmd_lms4000_emulator.cpp
  cmd_segment.cpp
)
target_link_libraries(stevedore PRIVATE stevedore_sim stevedore_vision stevedore_scan_heap nlohmann_json::nlohmann_json)
target_link_libraries(stevedore PRIVATE stevedore_sensors stevedore_sensors_emulator)
stevedore_set_warnings(stevedore)
target_link_libraries(stevedore PRIVATE stevedore_segmenters)
# The PLC bridge commands (issue 7): the register map and a PLC simulator for commissioning.
target_sources(stevedore PRIVATE cmd_plc_map.cpp cmd_plc_sim.cpp)
target_link_libraries(stevedore PRIVATE stevedore_plc)
target_sources(stevedore PRIVATE cmd_replay.cpp cmd_record_info.cpp replay_plc.cpp)
target_link_libraries(stevedore PRIVATE stevedore_record)
