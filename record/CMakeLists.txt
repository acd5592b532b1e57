# Recordings of processed scans (docs/recording-format.md) and the service's recorder.
add_library(stevedore_record STATIC
  crc32c.cpp
  recording.cpp
  recorder.cpp
  detect_yaml.cpp
  recording_source.cpp)
target_include_directories(stevedore_record PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_record PUBLIC stevedore_wire stevedore_vision yaml-cpp Threads::Threads)
target_compile_definitions(stevedore_record PRIVATE STEVEDORE_VERSION="${PROJECT_VERSION}")
stevedore_set_warnings(stevedore_record)
