# libFuzzer targets, added by sensors/CMakeLists.txt when STEVEDORE_BUILD_FUZZ=ON and the compiler
# is clang. Run them with tools/fuzz.sh.
#
# The parser sources are compiled into each target directly (not linked from their library)
# so that coverage instrumentation and the sanitizers cover them; what they call beyond that
# (Status, Scan, protobuf messages, libmodbus) is linked from the ordinary libraries, which the
# linker then takes only for the symbols the instrumented copies do not define.
set(_sensors ${PROJECT_SOURCE_DIR}/sensors/lms4000)
set(_sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
set(_warnings -Wall -Wextra -Wpedantic -Wshadow)

function(stevedore_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE stevedore_core nlohmann_json::nlohmann_json ${ARG_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${_sanitize} ${_warnings})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${_sanitize})
endfunction()

# CoLa-B framer + LMDscandata parser/serializer + reply classification.
stevedore_add_fuzzer(cola_b_fuzz SOURCES cola_b_fuzz.cpp ${_sensors}/cola_b.cpp
  ${_sensors}/lmd_scandata.cpp)
# pcapng/pcap reader + TCP reassembly + the whole decoder.
stevedore_add_fuzzer(pcapng_fuzz SOURCES pcapng_fuzz.cpp ${_sensors}/cola_b.cpp
  ${_sensors}/lmd_scandata.cpp ${_sensors}/pcapng.cpp ${_sensors}/decode.cpp)
# The sources of each further target; fuzz/replay.cmake compiles the same lists for the tests.
include(${CMAKE_CURRENT_LIST_DIR}/targets.cmake)
stevedore_add_fuzzer(scan_io_fuzz SOURCES ${stevedore_fuzz_scan_io_sources}
  LIBS ${stevedore_fuzz_scan_io_libs})
stevedore_add_fuzzer(recording_fuzz SOURCES ${stevedore_fuzz_recording_sources}
  LIBS ${stevedore_fuzz_recording_libs})
stevedore_add_fuzzer(modbus_fuzz SOURCES ${stevedore_fuzz_modbus_sources}
  LIBS ${stevedore_fuzz_modbus_libs})
stevedore_add_fuzzer(detect_params_fuzz SOURCES ${stevedore_fuzz_detect_params_sources}
  LIBS ${stevedore_fuzz_detect_params_libs})
stevedore_add_fuzzer(cell_yaml_fuzz SOURCES ${stevedore_fuzz_cell_yaml_sources}
  LIBS ${stevedore_fuzz_cell_yaml_libs})

# Writes the seed corpus of cola_b_fuzz (real frames from the TiM capture + synthetic LMS4000
# telegrams) and, with --generated, the seeds of the other targets (see extract_seeds.cpp).
# ToYaml comes from the cell YAML sources (stevedore_service would pull in gRPC).
list(SUBLIST stevedore_fuzz_cell_yaml_sources 1 -1 _config_sources)
add_executable(fuzz_seeds extract_seeds.cpp ${_sensors}/cola_b.cpp ${_sensors}/lmd_scandata.cpp
  ${_sensors}/pcapng.cpp ${_config_sources})
target_link_libraries(fuzz_seeds PRIVATE stevedore_core ${stevedore_fuzz_cell_yaml_libs})
target_compile_options(fuzz_seeds PRIVATE ${_warnings})
