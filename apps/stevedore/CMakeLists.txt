# The command-line tool: a thin main that dispatches to one file per subcommand.
#
# Two executables from these sources. `stevedore` is what users run; the plane segmenters
# (`segment`, `eval --method SEGMENTER`) and PCL's feature, segmentation, filter and sample
# consensus libraries under them (most of the relocations the loader binds at start, all
# BIND_NOW; docs/segmenters.md) live in the sibling `stevedore-segmenters`, which `stevedore`
# runs for those commands (apps/stevedore/segmenters_exec.hpp). Every other command starts
# without them. The replay command's work is the stevedore_replay library (replay/).
add_library(stevedore_cli_core STATIC
  cli.cpp
  cmd_demo.cpp
  cmd_detect.cpp
  cmd_info.cpp
  cmd_simulate.cpp
  cmd_lms4000_decode.cpp
  cmd_lms4000_emulator.cpp
  cmd_plc_map.cpp
  cmd_plc_sim.cpp
  cmd_replay.cpp
  cmd_record_info.cpp
  segmenters_exec.cpp
)
target_link_libraries(stevedore_cli_core PUBLIC stevedore_sim stevedore_vision stevedore_scan_heap
  nlohmann_json::nlohmann_json stevedore_sensors stevedore_sensors_emulator stevedore_plc
  stevedore_plc_detection
  stevedore_record stevedore_replay)
stevedore_set_warnings(stevedore_cli_core)

add_executable(stevedore main.cpp cmd_eval.cpp)
target_link_libraries(stevedore PRIVATE stevedore_cli_core)
# The one version: CMake's project(VERSION), as recordings and GetStatus carry it.
target_compile_definitions(stevedore PRIVATE STEVEDORE_VERSION="${PROJECT_VERSION}")
stevedore_set_warnings(stevedore)

add_executable(stevedore-segmenters segmenters_main.cpp cmd_eval.cpp cmd_segment.cpp)
target_compile_definitions(stevedore-segmenters PRIVATE STEVEDORE_WITH_SEGMENTERS=1)
target_link_libraries(stevedore-segmenters PRIVATE stevedore_cli_core stevedore_segmenters)
stevedore_set_warnings(stevedore-segmenters)
# Building `stevedore` builds the sibling it runs.
add_dependencies(stevedore stevedore-segmenters)

# stevedore runs stevedore-segmenters from its own directory: they install side by side.
install(TARGETS stevedore stevedore-segmenters RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
