# Regression replay of the fuzz targets in the ordinary build (included by tests/CMakeLists.txt):
# one executable per target, its fuzz file + fuzz/replay_main.cpp instead of libFuzzer, linked
# against the ordinary libraries, and one ctest that runs it over tests/data/fuzz/<target>/
# (the inputs that crashed it once, plus a few kept to show the replay checks something).
include(${CMAKE_CURRENT_LIST_DIR}/targets.cmake)
foreach(_target scan_io recording modbus detect_params cell_yaml)
  add_executable(fuzz_replay_${_target} ${stevedore_fuzz_${_target}_sources}
    ${CMAKE_CURRENT_LIST_DIR}/replay_main.cpp)
  target_link_libraries(fuzz_replay_${_target} PRIVATE ${stevedore_fuzz_${_target}_libs})
  stevedore_set_warnings(fuzz_replay_${_target})
  add_test(NAME fuzz_replay_${_target}
           COMMAND fuzz_replay_${_target} ${PROJECT_SOURCE_DIR}/tests/data/fuzz/${_target}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz_replay_${_target} PROPERTIES TIMEOUT 60)
endforeach()
