include(GoogleTest)

# stevedore_add_test(NAME SOURCES... LIBS libs...)
# Tests run from the project root; they find ../shared/data/real through test_paths.hpp.
function(stevedore_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    STEVEDORE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    STEVEDORE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  stevedore_set_warnings(${name})
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

stevedore_add_test(vision_scan_test SOURCES vision/scan_test.cpp LIBS stevedore_vision)
stevedore_add_test(vision_scan_io_test SOURCES vision/scan_io_test.cpp LIBS stevedore_vision pcl_io)
stevedore_add_test(sim_simulator_test SOURCES sim/simulator_test.cpp LIBS stevedore_sim)
stevedore_add_test(apps_cli_test SOURCES apps/cli_test.cpp LIBS stevedore_vision)
add_dependencies(apps_cli_test stevedore)
stevedore_add_test(sensors_cola_b_test SOURCES sensors/cola_b_test.cpp LIBS stevedore_sensors)
stevedore_add_test(sensors_lmd_scandata_test SOURCES sensors/lmd_scandata_test.cpp LIBS stevedore_sensors)
stevedore_add_test(sensors_pcapng_test SOURCES sensors/pcapng_test.cpp LIBS stevedore_sensors nlohmann_json::nlohmann_json)
stevedore_add_test(vision_segmenters_metrics_test SOURCES vision/segmenters_metrics_test.cpp LIBS stevedore_segmenters)
stevedore_add_test(vision_segmenters_registry_test SOURCES vision/segmenters_registry_test.cpp LIBS stevedore_segmenters)
stevedore_add_test(vision_segmenters_methods_test SOURCES vision/segmenters_methods_test.cpp LIBS stevedore_segmenters stevedore_sim)
